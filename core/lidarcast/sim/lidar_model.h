// How the simulated LiDAR fires: beam elevations, azimuth steps, range, noise and dropouts.
#pragma once

#include <vector>

#include "lidarcast/geometry/sensor_config.h"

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
  // Returns lost more often far away: the share dropped grows by far_dropout at max_range_m,
  // quadratically in range (weak echoes of dark or wet surfaces, glass).
  float far_dropout = 0.0f;
  float elevation_jitter_deg =
      0.0f;  // standard deviation of a firing's elevation around its beam's
  // The ego vehicle in the sensor's frame (x forward, z up): rays that enter this box give no
  // return (KITTI's HDL-64E sits on the car's roof, which hides most of its lowest beams).
  bool ego_vehicle = false;
  // Intensity = offset + gain x reflectivity x (1 - w + w cos(incidence)) + noise, in [0, 1]
  // (w: intensity_cos_weight; the defaults are the first model's Lambertian echo).
  float intensity_offset = 0.0f;
  float intensity_gain = 1.0f;
  float intensity_cos_weight = 1.0f;
  float intensity_noise = 0.02f;
  float ego_min[3] = {0, 0, 0};
  float ego_max[3] = {0, 0, 0};
};

// For KITTI's HDL-64E ("hdl64e", "apollo"): the 64 beam elevations KITTI's scans show (from
// +2.7 to -23.6 deg, measured per laser ring on real scans of KITTI Odometry 00), 2,083 steps at
// 10 Hz, the roof of the car, elevation jitter and more dropouts far away. For other sensors:
// `height` beams evenly over the field of view and `width` steps.
LidarModel DefaultLidarModel(const SensorConfig& sensor);

}  // namespace lidarcast::sim
