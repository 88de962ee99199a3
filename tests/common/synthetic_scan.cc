#include "synthetic_scan.h"

#include <cmath>
#include <random>

namespace lidarcast::testing {

PointCloud SyntheticScan(const SensorConfig& sensor, const SyntheticScanOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, o.noise_m);
  const double up = sensor.fov_up_rad();
  const double down = sensor.fov_down_rad();
  PointCloud cloud;
  cloud.points.reserve(static_cast<size_t>(sensor.height) * o.azimuth_steps);
  const int outer = o.ring_order ? sensor.height : o.azimuth_steps;
  const int inner = o.ring_order ? o.azimuth_steps : sensor.height;
  for (int i = 0; i < outer; ++i) {
    for (int k = 0; k < inner; ++k) {
      const int step = o.ring_order ? k : i;
      const int beam = o.ring_order ? i : k;
      const double yaw = M_PI - 2.0 * M_PI * (step + 0.3) / o.azimuth_steps;
      const double wall = 18.0 + 8.0 * std::sin(3.0 * yaw) + 4.0 * std::cos(7.0 * yaw);
      if (unit(rng) < o.dropout) continue;
      // Beams a little off the pixel rows, as real lasers are.
      const double pitch =
          up - (beam + 0.5 + 0.3 * std::sin(1.7 * beam)) / sensor.height * (up - down);
      double range = wall / std::cos(pitch);
      if (pitch < 0.0) range = std::min(range, o.sensor_height_m / std::sin(-pitch));
      range += noise(rng);
      if (range > sensor.max_range_m || range < sensor.min_range_m) continue;
      const Eigen::Vector3d dir(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw),
                                std::sin(pitch));
      cloud.points.push_back((dir * range).cast<float>());
      cloud.intensity.push_back(static_cast<float>(unit(rng)));
    }
  }
  return cloud;
}

}  // namespace lidarcast::testing
