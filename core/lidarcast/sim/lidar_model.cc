#include "lidarcast/sim/lidar_model.h"

namespace lidarcast::sim {

LidarModel DefaultLidarModel(const SensorConfig& sensor) {
  LidarModel model;
  const bool hdl64 = (sensor.name == "hdl64e" || sensor.name == "apollo") && sensor.height == 64;
  if (hdl64) {
    // Median elevation of each laser ring of a real KITTI scan (sequence 00, frame 20; rings
    // split where the azimuth wraps), top first. The upper block is spaced about 0.34 deg, the
    // lower one about 0.49 deg: not the even 0.44 deg of a 64-row range image.
    model.beam_elevation_deg = {
        2.70f,   2.32f,   2.06f,   1.60f,   1.33f,   0.91f,   0.66f,   0.30f,   -0.04f,  -0.44f,
        -0.75f,  -1.09f,  -1.48f,  -1.80f,  -2.13f,  -2.49f,  -2.76f,  -3.09f,  -3.37f,  -3.73f,
        -4.05f,  -4.40f,  -4.74f,  -5.07f,  -5.47f,  -5.81f,  -6.14f,  -6.42f,  -6.80f,  -7.16f,
        -7.39f,  -7.77f,  -8.38f,  -8.89f,  -9.36f,  -9.76f,  -10.22f, -10.82f, -11.31f, -11.72f,
        -12.16f, -12.59f, -13.12f, -13.63f, -14.21f, -14.63f, -15.13f, -15.49f, -16.10f, -16.62f,
        -17.18f, -17.63f, -18.13f, -18.54f, -18.98f, -19.54f, -20.04f, -20.65f, -21.10f, -21.51f,
        -21.97f, -22.59f, -23.05f, -23.56f};
    model.azimuth_steps = 2083;
    model.elevation_jitter_deg = 0.08f;
    model.far_dropout = 0.25f;
    // The roof of the car below the sensor (1.73 m above the road).
    model.ego_vehicle = true;
    model.intensity_offset = 0.19f;
    model.intensity_gain = 0.6f;
    model.intensity_cos_weight = 0.6f;
    model.intensity_noise = 0.05f;
    const float lo[3] = {-1.2f, -0.6f, -1.73f}, hi[3] = {0.7f, 0.6f, -0.38f};
    for (int k = 0; k < 3; ++k) model.ego_min[k] = lo[k], model.ego_max[k] = hi[k];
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
