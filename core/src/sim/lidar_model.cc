#include "lidarcast/sim/lidar_model.h"

namespace lidarcast::sim {

LidarModel DefaultLidarModel(const SensorConfig& sensor) {
  LidarModel model;
  const bool hdl64 = (sensor.name == "hdl64e" || sensor.name == "apollo") && sensor.height == 64;
  if (hdl64) {
    // Upper block: 32 lasers from +2 to -8.33 deg; lower block: 32 from -8.83 to -24.8 deg.
    for (int i = 0; i < 32; ++i) model.beam_elevation_deg.push_back(2.0f - i * (10.33f / 31));
    for (int i = 0; i < 32; ++i) model.beam_elevation_deg.push_back(-8.83f - i * (15.97f / 31));
    model.azimuth_steps = 2083;
    return model;
  }
  const int n = sensor.height;
  const double up = sensor.fov_up_deg;
  const double down = sensor.fov_down_deg;
  for (int i = 0; i < n; ++i) {
    model.beam_elevation_deg.push_back(
        static_cast<float>(n == 1 ? 0.5 * (up + down) : up - (up - down) * (i + 0.5) / n));
  }
  model.azimuth_steps = sensor.width;
  model.max_range_m = static_cast<float>(sensor.max_range_m);
  return model;
}

}  // namespace lidarcast::sim
