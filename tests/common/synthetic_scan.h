// A LiDAR-like scan cast analytically against a ground plane and a wavy wall around the sensor:
// points in firing order, beams not aligned with pixel rows, dropouts and range noise. Used by
// tests and benchmarks that need a realistic point distribution without the simulator.
#pragma once

#include <cstdint>

#include "lidarcast/geometry/point_cloud.h"
#include "lidarcast/geometry/sensor_config.h"

namespace lidarcast::testing {

struct SyntheticScanOptions {
  int azimuth_steps = 2000;
  double dropout = 0.05;
  double noise_m = 0.02;
  double sensor_height_m = 1.73;
  uint64_t seed = 1;
  // Firing order (all beams of one azimuth, then the next: Velodyne packets, Ouster) or ring
  // order (one beam all around, then the next: how KITTI's .bin files are sorted).
  bool ring_order = false;
};

PointCloud SyntheticScan(const SensorConfig& sensor, const SyntheticScanOptions& options = {});

}  // namespace lidarcast::testing
