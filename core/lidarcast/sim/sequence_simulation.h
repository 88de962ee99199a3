// Simulates one drive and writes it in the KITTI Odometry layout: velodyne/NNNNNN.bin,
// poses.txt, times.txt, calib.txt, optionally agents/NNNNNN.json and render/NNNNNN_*.png.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>

#include "absl/status/statusor.h"
#include "lidarcast/geometry/sensor_config.h"
#include "lidarcast/sim/lidar_model.h"
#include "lidarcast/sim/town_config.h"

namespace lidarcast::sim {

struct SimulationConfig {
  TownConfig town;
  SensorConfig sensor;  // the range image of --render; the beams come from `lidar`
  LidarModel lidar;
  int frames = 100;
  double rate_hz = 10.0;
  double warmup_s = 3.0;         // traffic runs this long before the first frame
  float mount_height_m = 1.73f;  // sensor above the ground, as on KITTI's car
  uint64_t seed = 0;
  bool write_agents = false;
  bool render = false;
  int threads = 0;
};

struct SequenceSummary {
  int frames = 0;
  int64_t points_min = 0;
  int64_t points_max = 0;
  double points_mean = 0.0;
  double distance_m = 0.0;
  double speed_max_mps = 0.0;
  int agents = 0;
  int64_t world_triangles = 0;
  double seconds = 0.0;
};

// progress(frames_done) is called after every frame.
absl::StatusOr<SequenceSummary> SimulateSequence(const SimulationConfig& config,
                                                 const std::filesystem::path& sequence_dir,
                                                 const std::function<void(int)>& progress = {});

}  // namespace lidarcast::sim
