// The --sensor flag (a preset or a JSON file) and per-field overrides, shared by the tools.
#pragma once

#include "absl/status/statusor.h"
#include "lidarcast/geometry/sensor_config.h"

namespace lidarcast::tools {

absl::StatusOr<SensorConfig> SensorFromFlags();

}  // namespace lidarcast::tools
