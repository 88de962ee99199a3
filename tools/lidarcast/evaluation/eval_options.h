// What lidarcast-eval is asked for: the model, the drives, how scans are placed, where to write.
#pragma once

#include <string>

#include "absl/status/status.h"
#include "lidarcast/drive/recorded_drive.h"
#include "lidarcast/geometry/sensor_config.h"

namespace lidarcast {

struct EvalOptions {
  std::string model;  // a model file, or empty: the baselines only, at `sensor`
  std::string dataset;
  std::string sequences = "08-10";
  int samples = 200;  // windows at most, spread evenly over the split
  int future = 5;     // steps for the baselines when there is no model
  bool sampled = false;
  double mask_threshold = -1;              // -1: the model's own
  std::string truth_resolution = "model";  // model or full
  bool icp = false;
  std::string odometry = "session";  // session, window or pair
  std::string out_dir = "eval-out";
  DriveOptions drive;
  SensorConfig sensor;  // read only without a model
};

// INVALID_ARGUMENT naming the option whose value is not one it takes.
absl::Status ValidateEvalOptions(const EvalOptions& options);

}  // namespace lidarcast
