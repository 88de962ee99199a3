// How the simulated LiDAR fires: beam elevations, azimuth steps, range, noise and dropouts.
#pragma once

#include <vector>

#include "lidarcast/sensor_config.h"

namespace lidarcast::sim {

struct LidarModel {
  std::vector<float> beam_elevation_deg;  // one per beam, top first
  int azimuth_steps = 2083;               // firings per turn
  float min_range_m = 0.9f;
  float max_range_m = 120.0f;    // no return beyond
  float range_noise_m = 0.02f;   // standard deviation along the ray
  float dropout = 0.02f;         // share of returns lost at random
  float min_signal = 0.01f;      // reflectivity x cos(incidence) x (50 m / range)^2 below: lost
  bool rolling_shutter = false;  // the sensor moves while it turns
};

// For KITTI's HDL-64E ("hdl64e", "apollo"): 64 beams in the sensor's two blocks from +2 to
// -24.8 deg and 2,083 steps at 10 Hz. For other sensors: `height` beams evenly over the field of
// view and `width` steps.
LidarModel DefaultLidarModel(const SensorConfig& sensor);

}  // namespace lidarcast::sim
