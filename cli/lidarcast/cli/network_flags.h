// Architectures named on the command line, shared by the tools that build networks.
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "lidarcast/geometry/sensor_config.h"
#include "lidarcast/model/network_config.h"

namespace lidarcast::tools {

// "default", "small", or the path of a JSON file with every NetworkConfig field.
absl::StatusOr<NetworkConfig> NetworkByName(const std::string& name);

// The sensor's geometry at the network's image size (e.g. HDL-64E at 16 x 128 for the small
// configuration); unchanged when the sizes already agree.
SensorConfig SensorForNetwork(SensorConfig sensor, const NetworkConfig& network);

}  // namespace lidarcast::tools
