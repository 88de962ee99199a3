// A rotating LiDAR's geometry fitted from its own scans: its beams (the peaks of the points'
// elevation histogram), the range image's rows and vertical field of view that put one beam in
// each row, its azimuth steps (the spacing of one beam's points around the turn), the ranges it
// measured and, where the ground shows, how high it is mounted. For a sensor lidarcast has no
// preset for, or to check a preset against recordings.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/geometry/point_cloud.h"
#include "lidarcast/geometry/sensor_config.h"

namespace lidarcast {

struct FittedSensor {
  SensorConfig config;                      // name "fitted" unless given
  std::vector<double> beam_elevations_deg;  // the beams found, top first
  // How far the beams sit off their rows' centres, in rows (0: evenly spaced beams).
  double mean_row_offset = 0.0;
  double max_row_offset = 0.0;
  double azimuth_step_deg = 0.0;  // measured, before width was rounded to a usual count
  double mount_height_m = -1.0;   // the ground's depth below the sensor; -1 where not seen
  int64_t points = 0;             // the points the fit used
};

// scans: a few (10-50) scans of one sensor, in its frame. Refused with a message where the
// points show no beams (fewer than 1,000 points, or no elevation peaks).
absl::StatusOr<FittedSensor> FitSensor(const std::vector<PointCloud>& scans,
                                       const std::string& name = "fitted");

}  // namespace lidarcast
