#include "lidarcast/geometry/voxel_map.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>

namespace lidarcast {

VoxelMap::VoxelMap(double voxel_m, double max_distance_m, int max_points_per_voxel)
    : voxel_m_(voxel_m),
      inv_voxel_(1.0 / voxel_m),
      max_distance_m_(max_distance_m),
      min_spacing_sq_(voxel_m * voxel_m / max_points_per_voxel),
      max_points_(max_points_per_voxel) {}

size_t VoxelMap::points() const {
  size_t n = 0;
  for (const auto& [key, voxel] : voxels_) n += voxel.points.size();
  return n;
}

void VoxelMap::Update(const std::vector<Eigen::Vector3f>& points, const Pose& pose) {
  for (const Eigen::Vector3f& p : points) {
    if (!p.allFinite()) continue;
    const Eigen::Vector3d w = pose * p.cast<double>();
    Voxel& voxel = voxels_[KeyOf(w)];
    if (static_cast<int>(voxel.points.size()) >= max_points_) continue;
    bool spaced = true;
    for (const Eigen::Vector3d& q : voxel.points)
      spaced = spaced && (q - w).squaredNorm() >= min_spacing_sq_;
    if (spaced) voxel.points.push_back(w), voxel.stale = true;
  }
  const Eigen::Vector3d origin = pose.translation();
  const double max_sq = max_distance_m_ * max_distance_m_;
  absl::erase_if(voxels_, [&](const auto& entry) {
    return entry.second.points.empty() ||
           (entry.second.points.front() - origin).squaredNorm() > max_sq;
  });
  for (auto& [key, voxel] : voxels_) {
    if (!voxel.stale) continue;
    voxel.stale = false;
    voxel.normal.setZero();
    if (voxel.points.size() < 5) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& p : voxel.points) mean += p;
    mean /= static_cast<double>(voxel.points.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const Eigen::Vector3d& p : voxel.points) cov += (p - mean) * (p - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    if (eig.eigenvalues()(0) < 0.3 * eig.eigenvalues()(1)) voxel.normal = eig.eigenvectors().col(0);
  }
}

bool VoxelMap::Nearest(const Eigen::Vector3d& query, Eigen::Vector3d* nearest,
                       double* squared_distance, Eigen::Vector3d* normal) const {
  const Eigen::Vector3i key = KeyOf(query);
  double best = std::numeric_limits<double>::infinity();
  for (int dx = -1; dx <= 1; ++dx) {
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dz = -1; dz <= 1; ++dz) {
        const auto it = voxels_.find(Eigen::Vector3i(key.x() + dx, key.y() + dy, key.z() + dz));
        if (it == voxels_.end()) continue;
        for (const Eigen::Vector3d& p : it->second.points) {
          const double d = (p - query).squaredNorm();
          if (d < best) {
            best = d;
            *nearest = p;
            if (normal != nullptr) *normal = it->second.normal;
          }
        }
      }
    }
  }
  *squared_distance = best;
  return std::isfinite(best);
}

}  // namespace lidarcast
