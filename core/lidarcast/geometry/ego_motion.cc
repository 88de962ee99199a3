#include "lidarcast/geometry/ego_motion.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <unordered_map>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/parallel_for.h"
#include "lidarcast/geometry/point_kd_tree.h"
#include "lidarcast/geometry/rigid_update.h"
#include "lidarcast/geometry/voxel_map.h"

namespace lidarcast {
namespace {

struct VoxelEq {
  bool operator()(const Eigen::Vector3i& a, const Eigen::Vector3i& b) const { return a == b; }
};

}  // namespace

Pose RelativeMotion(const Pose& older, const Pose& newer) { return older.inverse() * newer; }

PointCloud VoxelDownsample(const PointCloud& cloud, double voxel_m) {
  std::unordered_map<Eigen::Vector3i, std::pair<Eigen::Vector3d, int>, VoxelKeyHash, VoxelEq>
      voxels;
  std::vector<Eigen::Vector3i> order;
  for (const Eigen::Vector3f& p : cloud.points) {
    if (!p.allFinite()) continue;
    const Eigen::Vector3i key = (p.cast<double>() / voxel_m).array().floor().cast<int>();
    auto [it, inserted] = voxels.try_emplace(key, Eigen::Vector3d::Zero(), 0);
    if (inserted) order.push_back(key);
    it->second.first += p.cast<double>();
    ++it->second.second;
  }
  PointCloud out;
  out.points.reserve(order.size());
  for (const Eigen::Vector3i& key : order) {  // insertion order keeps the result deterministic
    const auto& [sum, n] = voxels.at(key);
    out.points.push_back((sum / n).cast<float>());
  }
  return out;
}

absl::StatusOr<IcpResult> EstimateMotionIcp(const PointCloud& newer, const PointCloud& older,
                                            const Pose& initial, const IcpOptions& o) {
  const PointCloud source =
      VoxelDownsample(newer, o.source_voxel_m > 0 ? o.source_voxel_m : o.voxel_m);
  const PointCloud target = VoxelDownsample(older, o.voxel_m);
  if (source.size() < 10 || target.size() < 10) {
    return absl::FailedPreconditionError(absl::StrCat("ICP needs at least 10 voxels per scan, got ",
                                                      source.size(), " and ", target.size()));
  }
  PointKdTree tree(target.points);
  // Target normals from the covariance of each point's neighbourhood.
  std::vector<Eigen::Vector3d> normals(target.size(), Eigen::Vector3d::Zero());
  std::vector<uint8_t> planar(target.size(), 0);  // not vector<bool>: written from threads
  constexpr int64_t kMinBlock = 512;
  internal::ParallelFor(
      static_cast<int64_t>(target.size()), o.threads, kMinBlock,
      [&](int64_t begin, int64_t end, int) {
        for (int64_t i = begin; i < end; ++i) {
          const std::vector<Neighbor> nn = tree.Knn(target.points[i], o.normal_neighbors);
          if (nn.size() < 5) continue;
          Eigen::Vector3d mean = Eigen::Vector3d::Zero();
          for (const Neighbor& n : nn) mean += target.points[n.index].cast<double>();
          mean /= static_cast<double>(nn.size());
          Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
          for (const Neighbor& n : nn) {
            const Eigen::Vector3d d = target.points[n.index].cast<double>() - mean;
            cov += d * d.transpose();
          }
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
          normals[i] = eig.eigenvectors().col(0);
          planar[i] = eig.eigenvalues()(0) < 0.3 * eig.eigenvalues()(1) ? 1 : 0;
        }
      });
  IcpResult result;
  Pose T = initial;
  for (int it = 0; it < o.max_iterations; ++it) {
    // Gauss-Newton sums per block of source points, added in block order (deterministic).
    struct Sums {
      Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
      double sq = 0.0;
      int used = 0;
    };
    constexpr int kBlocks = 8;
    std::vector<Sums> partial(kBlocks);
    const int64_t n = static_cast<int64_t>(source.size());
    internal::ParallelFor(kBlocks, o.threads, 1, [&](int64_t first, int64_t last, int) {
      for (int64_t block = first; block < last; ++block) {
        Sums& sums = partial[block];
        for (int64_t i = n * block / kBlocks; i < n * (block + 1) / kBlocks; ++i) {
          const Eigen::Vector3d p = T * source.points[i].cast<double>();
          const Neighbor nn = tree.Nearest(p.cast<float>());
          if (nn.index < 0 ||
              nn.squared_distance > o.max_correspondence_m * o.max_correspondence_m ||
              !planar[nn.index]) {
            continue;
          }
          const Eigen::Vector3d& normal = normals[nn.index];
          const double r = normal.dot(p - target.points[nn.index].cast<double>());
          Eigen::Matrix<double, 6, 1> J;
          J.head<3>() = normal;
          J.tail<3>() = p.cross(normal);
          const double w = std::abs(r) <= o.huber_m ? 1.0 : o.huber_m / std::abs(r);
          sums.H += w * J * J.transpose();
          sums.g += w * J * r;
          sums.sq += r * r;
          ++sums.used;
        }
      }
    });
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    double sq = 0.0;
    int used = 0;
    for (const Sums& sums : partial) {
      H += sums.H;
      g += sums.g;
      sq += sums.sq;
      used += sums.used;
    }
    if (used < 6) return absl::FailedPreconditionError("ICP: too few correspondences");
    const Eigen::Matrix<double, 6, 1> delta = H.ldlt().solve(-g);
    T = RigidUpdate(delta) * T;
    result.iterations = it + 1;
    result.correspondences = used;
    result.rms_residual_m = std::sqrt(sq / used);
    if (delta.norm() < o.converged_step) break;
  }
  result.motion = T;
  return result;
}

}  // namespace lidarcast
