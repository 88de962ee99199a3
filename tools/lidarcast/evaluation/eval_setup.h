// The model lidarcast-eval measures (none: the baselines only) and the sizes it runs at.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "lidarcast/evaluation/eval_options.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/geometry/sensor_config.h"
#include "lidarcast/predict/engine.h"

namespace lidarcast {

struct EvalSetup {
  std::unique_ptr<Engine> engine;
  SensorConfig sensor;        // the model's input
  SensorConfig truth_sensor;  // the truth's and the baselines'
  bool same_size = true;
  int past = 5;
  int future = 5;
  std::optional<RangeProjector> projector;        // at `sensor`
  std::optional<RangeProjector> truth_projector;  // at `truth_sensor`
};

// The sensor the truth and the baselines are evaluated at: the model's ("model"), or its
// preset's full size ("full"; a sensor named "PRESET-..." is that preset's).
absl::StatusOr<SensorConfig> TruthSensor(const SensorConfig& model_sensor, const std::string& mode);

absl::StatusOr<EvalSetup> LoadModelAndSensors(const EvalOptions& options);

}  // namespace lidarcast
