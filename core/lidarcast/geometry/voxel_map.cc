#include "lidarcast/geometry/voxel_map.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>

namespace lidarcast {

VoxelMap::VoxelMap(double voxel_m, double max_distance_m, int max_points_per_voxel)
    : voxel_m_(voxel_m),
      inv_voxel_(1.0 / voxel_m),
      max_distance_m_(max_distance_m),
      min_spacing_sq_(static_cast<float>(voxel_m * voxel_m / max_points_per_voxel)),
      max_points_(max_points_per_voxel) {}

size_t VoxelMap::points() const {
  size_t n = 0;
  for (const Voxel& voxel : voxels_) n += static_cast<size_t>(voxel.count);
  return n;
}

void VoxelMap::Clear() {
  voxels_.clear();
  offsets_.clear();
  index_.clear();
}

void VoxelMap::RemoveVoxel(size_t i) {
  index_.erase(voxels_[i].key);
  const size_t last = voxels_.size() - 1;
  if (i != last) {
    voxels_[i] = voxels_[last];
    std::copy_n(PointsOf(last), 3 * max_points_, PointsOf(i));
    index_[voxels_[i].key] = static_cast<uint32_t>(i);
  }
  voxels_.pop_back();
  offsets_.resize(voxels_.size() * 3 * max_points_);
}

void VoxelMap::Update(const std::vector<Eigen::Vector3f>& points, const Pose& pose) {
  const size_t block = 3 * static_cast<size_t>(max_points_);
  for (const Eigen::Vector3f& p : points) {
    if (!p.allFinite()) continue;
    const Eigen::Vector3d w = pose * p.cast<double>();
    const Eigen::Vector3i key = KeyOf(w);
    const auto [it, added] = index_.try_emplace(key, static_cast<uint32_t>(voxels_.size()));
    if (added) {
      voxels_.push_back(Voxel{key});
      offsets_.resize(voxels_.size() * block);
    }
    Voxel& voxel = voxels_[it->second];
    if (voxel.count >= max_points_) continue;
    float* xs = PointsOf(it->second);
    float* ys = xs + max_points_;
    float* zs = ys + max_points_;
    const Eigen::Vector3f o = (w - CornerOf(key)).cast<float>();
    bool spaced = true;
    for (int j = 0; j < voxel.count; ++j) {
      const float dx = xs[j] - o.x(), dy = ys[j] - o.y(), dz = zs[j] - o.z();
      spaced = spaced && dx * dx + dy * dy + dz * dz >= min_spacing_sq_;
    }
    if (!spaced) continue;
    xs[voxel.count] = o.x();
    ys[voxel.count] = o.y();
    zs[voxel.count] = o.z();
    ++voxel.count;
    voxel.stale = true;
  }
  const Eigen::Vector3d origin = pose.translation();
  const double max_sq = max_distance_m_ * max_distance_m_;
  for (size_t i = 0; i < voxels_.size();) {
    const float* xs = PointsOf(i);
    const Eigen::Vector3d first =
        CornerOf(voxels_[i].key) + Eigen::Vector3d(xs[0], xs[max_points_], xs[2 * max_points_]);
    if ((first - origin).squaredNorm() > max_sq) {
      RemoveVoxel(i);
    } else {
      ++i;
    }
  }
  for (size_t i = 0; i < voxels_.size(); ++i) {
    Voxel& voxel = voxels_[i];
    if (!voxel.stale) continue;
    voxel.stale = false;
    voxel.normal.setZero();
    if (voxel.count < 5) continue;
    const float* xs = PointsOf(i);
    const auto point = [&](int j) {
      return Eigen::Vector3d(xs[j], xs[max_points_ + j], xs[2 * max_points_ + j]);
    };
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int j = 0; j < voxel.count; ++j) mean += point(j);
    mean /= static_cast<double>(voxel.count);
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (int j = 0; j < voxel.count; ++j) cov += (point(j) - mean) * (point(j) - mean).transpose();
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
  const float max_sq = max_squared_distance < std::numeric_limits<float>::max()
                           ? static_cast<float>(max_squared_distance)
                           : std::numeric_limits<float>::infinity();
  float best = std::numeric_limits<float>::infinity();
  int best_voxel = -1, best_point = 0;
  const auto visit = [&](int dx, int dy, int dz) {
    const double bound = gap_sq[0][dx + 1] + gap_sq[1][dy + 1] + gap_sq[2][dz + 1];
    if (bound >= max_squared_distance || bound >= best) return;
    const Eigen::Vector3i at(key.x() + dx, key.y() + dy, key.z() + dz);
    const auto it = index_.find(at);
    if (it == index_.end()) return;
    const Eigen::Vector3f q = (query - CornerOf(at)).cast<float>();
    const float* xs = PointsOf(it->second);
    const float* ys = xs + max_points_;
    const float* zs = ys + max_points_;
    const int count = voxels_[it->second].count;
    for (int j = 0; j < count; ++j) {
      const float ex = xs[j] - q.x(), ey = ys[j] - q.y(), ez = zs[j] - q.z();
      const float d = ex * ex + ey * ey + ez * ez;
      if (d < best && d < max_sq) {
        best = d;
        best_voxel = static_cast<int>(it->second);
        best_point = j;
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
  if (best_voxel < 0) {
    *squared_distance = std::numeric_limits<double>::infinity();
    return false;
  }
  const Voxel& voxel = voxels_[static_cast<size_t>(best_voxel)];
  const float* xs = PointsOf(static_cast<size_t>(best_voxel));
  *nearest = CornerOf(voxel.key) + Eigen::Vector3d(xs[best_point], xs[max_points_ + best_point],
                                                   xs[2 * max_points_ + best_point]);
  *squared_distance = (*nearest - query).squaredNorm();
  if (normal != nullptr) *normal = voxel.normal;
  return true;
}

}  // namespace lidarcast
