// Scans unlike the model's sensor: a scan whose points the model's sensor could not have measured
// (above or below its vertical field of view, beyond its range) or more points than its range
// image has pixels comes from another sensor, and its predictions are likely wrong. Measured on
// real HDL-64E scans: at most 0.4% of points outside the field of view (1 degree of tolerance),
// none beyond 85 m, 0.87-0.95 points per pixel; simulated VLP-16, VLP-32C and OS1-128 scans have
// 24-35% outside the HDL-64E's field of view (tests/sim/scan_fit_test.cc).
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "lidarcast/geometry/scan_fit.h"
#include "lidarcast/geometry/sensor_config.h"

namespace lidarcast::server {

enum class SensorMismatchMode {
  kOff,     // not checked
  kWarn,    // answered, with the mismatch on the Prediction, counted and logged once per session
  kRefuse,  // FAILED_PRECONDITION naming what differs
};

absl::StatusOr<SensorMismatchMode> ParseSensorMismatchMode(absl::string_view text);

struct SensorMismatchOptions {
  SensorMismatchMode mode = SensorMismatchMode::kWarn;
  double max_outside_fov_share = 0.05;
  double max_beyond_range_share = 0.05;
  double max_points_per_pixel = 1.5;

  absl::Status Validate() const;
};

struct SensorMismatch {
  std::string reason;  // "vertical_fov", "range", "density" (lidarcast.v1.SensorMismatch)
  std::string message;
};

// The ways a scan of `fit` differs from `sensor` beyond the options' thresholds; empty where it
// fits (or the mode is kOff).
std::vector<SensorMismatch> FindSensorMismatches(const ScanFit& fit, const SensorConfig& sensor,
                                                 const SensorMismatchOptions& options);

// One line for a status or a log: "model 'NAME' (sensor hdl64e): MESSAGE; MESSAGE".
std::string DescribeSensorMismatches(const std::vector<SensorMismatch>& mismatches,
                                     absl::string_view model, const SensorConfig& sensor);

}  // namespace lidarcast::server
