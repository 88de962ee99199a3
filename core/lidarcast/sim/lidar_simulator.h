// Ray casting of a LiDAR sweep through Embree (3 or 4) against the static town and the agents.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/geometry/point_cloud.h"
#include "lidarcast/sim/lidar_model.h"
#include "lidarcast/sim/mesh.h"
#include "lidarcast/sim/traffic.h"

namespace lidarcast::sim {

struct SweepPoses {
  Eigen::Isometry3d sensor;       // the frame the points are given in (the scan's timestamp)
  Eigen::Isometry3d sweep_start;  // with rolling shutter: where the first firing happens
  Eigen::Isometry3d sweep_end;    // and the last
};

class LidarSimulator {
 public:
  // threads: 0 for all cores.
  static absl::StatusOr<std::unique_ptr<LidarSimulator>> Create(const TriangleMesh& world,
                                                                const LidarModel& model,
                                                                int threads = 0);
  ~LidarSimulator();
  LidarSimulator(const LidarSimulator&) = delete;
  LidarSimulator& operator=(const LidarSimulator&) = delete;

  const LidarModel& model() const { return model_; }
  // One sweep: points in the sensor frame, beam by beam from the top (KITTI's ring order), with
  // intensity in [0, 1]. seed makes noise and dropouts reproducible.
  PointCloud Scan(const SweepPoses& poses, const std::vector<AgentState>& agents,
                  uint64_t seed) const;

 private:
  struct Embree;
  LidarSimulator(const LidarModel& model, int threads);
  LidarModel model_;
  int threads_;
  std::unique_ptr<Embree> embree_;
};

}  // namespace lidarcast::sim
