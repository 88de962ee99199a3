// The geometry of a rotating LiDAR as lidarcast sees it: the size of its range image, its vertical
// field of view and the ranges it measures.
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace lidarcast {

struct SensorConfig {
  std::string name = "hdl64e";
  int height = 64;              // beams, rows of the range image
  int width = 2048;             // azimuth steps, columns of the range image
  double fov_up_deg = 3.0;      // upper edge of the vertical field of view
  double fov_down_deg = -25.0;  // lower edge (negative below the horizon)
  double min_range_m = 1.0;
  double max_range_m = 85.0;
  // Turns per second: the period of its scans (10 Hz: 100 ms), which a session expects between
  // consecutive scans and which the model's training windows had.
  double scan_rate_hz = 10.0;

  double fov_up_rad() const;
  double fov_down_rad() const;
  // Total vertical field of view, |fov_up| + |fov_down| as the reference computes it.
  double fov_rad() const;
  int pixel_count() const { return height * width; }

  // Rejects sizes, angles and ranges that cannot describe a sensor, naming the field.
  absl::Status Validate() const;

  bool operator==(const SensorConfig& other) const;
  bool operator!=(const SensorConfig& other) const { return !(*this == other); }
};

// Presets: "hdl64e" (KITTI), "apollo" (HDL-64E with the paper's 110 m Apollo range), "vlp16",
// "vlp32c", "os1-64", "os1-128".
absl::StatusOr<SensorConfig> SensorPreset(absl::string_view name);
std::vector<std::string> SensorPresetNames();

// JSON object with the field names of SensorConfig; an optional "preset" key gives the base values
// that the other keys override. Unknown keys are rejected so that typos do not pass silently.
absl::StatusOr<SensorConfig> SensorConfigFromJson(absl::string_view json_text);
std::string SensorConfigToJson(const SensorConfig& config);

// A preset name, or the path of a JSON file as above.
absl::StatusOr<SensorConfig> LoadSensorConfig(absl::string_view preset_or_path);

}  // namespace lidarcast
