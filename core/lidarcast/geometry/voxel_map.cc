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
                       double* squared_distance, Eigen::Vector3d* normal,
                       double max_squared_distance) const {
  const Eigen::Vector3i key = KeyOf(query);
  // Per axis, the squared distance from the query to the slab of the voxels below, its own
  // (0) and above: a neighbour's points lie at least the sum of its three axes away.
  double gap_sq[3][3];
  for (int a = 0; a < 3; ++a) {
    const double below = query(a) - key(a) * voxel_m_;
    const double above = (key(a) + 1) * voxel_m_ - query(a);
    gap_sq[a][0] = below * below;
    gap_sq[a][1] = 0.0;
    gap_sq[a][2] = above * above;
  }
  double best = std::numeric_limits<double>::infinity();
  bool found = false;
  const auto visit = [&](int dx, int dy, int dz) {
    const double bound = gap_sq[0][dx + 1] + gap_sq[1][dy + 1] + gap_sq[2][dz + 1];
    if (bound >= max_squared_distance || bound >= best) return;
    const auto it = voxels_.find(Eigen::Vector3i(key.x() + dx, key.y() + dy, key.z() + dz));
    if (it == voxels_.end()) return;
    for (const Eigen::Vector3d& p : it->second.points) {
      const double d = (p - query).squaredNorm();
      if (d < best && d < max_squared_distance) {
        best = d;
        found = true;
        *nearest = p;
        if (normal != nullptr) *normal = it->second.normal;
      }
    }
  };
  visit(0, 0, 0);  // first: its points bound the search of the others
  for (int dx = -1; dx <= 1; ++dx) {
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dz = -1; dz <= 1; ++dz) {
        if (dx != 0 || dy != 0 || dz != 0) visit(dx, dy, dz);
      }
    }
  }
  *squared_distance = best;
  return found;
}

}  // namespace lidarcast
