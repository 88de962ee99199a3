// A local map of a sensor's recent scans for registration, after KISS-ICP (Vizzo et al., RA-L
// 2023): world points hashed into cubic voxels, at most a few per voxel, voxels far from the
// sensor dropped; a point's correspondence is the nearest map point in its voxel and the 26
// around it.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "lidarcast/geometry/pose.h"

namespace lidarcast {

struct VoxelKeyHash {
  size_t operator()(const Eigen::Vector3i& v) const {
    return static_cast<size_t>(v.x()) * 73856093u ^ static_cast<size_t>(v.y()) * 19349663u ^
           static_cast<size_t>(v.z()) * 83492791u;
  }
};

class VoxelMap {
 public:
  VoxelMap(double voxel_m, double max_distance_m, int max_points_per_voxel);

  bool empty() const { return voxels_.empty(); }
  size_t voxels() const { return voxels_.size(); }
  size_t points() const;
  void Clear();

  // Adds the points (sensor frame) seen from `pose` (a voxel takes a point while it holds fewer
  // than max_points_per_voxel and none closer than voxel / sqrt(max_points_per_voxel)), drops the
  // voxels whose first point lies farther than max_distance_m from the pose's origin.
  void Update(const std::vector<Eigen::Vector3f>& points, const Pose& pose);

  // The nearest map point to `query` (world) among its voxel and the 26 neighbours; false where
  // they hold none. normal (optional): the unit normal of the points of the nearest point's
  // voxel where they lie on a plane (at least 5, the smallest spread under 0.3 of the next), else
  // zero. Only points closer than sqrt(max_squared_distance) count: the neighbours that lie
  // farther are not looked up.
  bool Nearest(const Eigen::Vector3d& query, Eigen::Vector3d* nearest, double* squared_distance,
               Eigen::Vector3d* normal = nullptr,
               double max_squared_distance = std::numeric_limits<double>::infinity()) const;

 private:
  Eigen::Vector3i KeyOf(const Eigen::Vector3d& p) const {
    return (p * inv_voxel_).array().floor().cast<int>();
  }

  Eigen::Vector3d CornerOf(const Eigen::Vector3i& key) const {
    return key.cast<double>() * voxel_m_;
  }
  // Voxel i's points as float offsets from its lowest corner (exact to a few nm however far the
  // sensor drives), x, y and z each in a row of max_points_, one block of 3 * max_points_ per
  // voxel in voxels_' order: a search reads one voxel's points from 3 short rows.
  float* PointsOf(size_t i) { return offsets_.data() + i * 3 * max_points_; }
  const float* PointsOf(size_t i) const { return offsets_.data() + i * 3 * max_points_; }
  void RemoveVoxel(size_t i);

  double voxel_m_, inv_voxel_, max_distance_m_;
  float min_spacing_sq_;
  int max_points_;
  struct Voxel {
    Eigen::Vector3i key;
    int count = 0;
    bool stale = true;                                 // points added since the normal
    Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // zero: not planar
  };
  std::vector<Voxel> voxels_;
  std::vector<float> offsets_;
  absl::flat_hash_map<Eigen::Vector3i, uint32_t, VoxelKeyHash> index_;  // key -> voxels_ slot
};

}  // namespace lidarcast
