#include "lidarcast/geometry/scan_odometry.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <string>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "lidarcast/base/parallel_for.h"
#include "lidarcast/geometry/rigid_update.h"

namespace lidarcast {
namespace {

// Rounding leaves a product of rotations a little off orthonormal, and Isometry3d::inverse (the
// transpose) turns that into a scale that the constant-motion guess compounds frame by frame.
Pose Orthonormalized(const Pose& pose) {
  Pose out = pose;
  out.linear() = Eigen::Quaterniond(pose.linear()).normalized().toRotationMatrix();
  return out;
}

// How far a deviation from the guess moves a point at max_range: translation plus the chord
// of the rotation (KISS-ICP's model error).
double DeviationOf(const Pose& deviation, double max_range_m) {
  const double cos_angle = std::clamp((deviation.linear().trace() - 1.0) / 2.0, -1.0, 1.0);
  const double angle = std::acos(cos_angle);
  return deviation.translation().norm() + 2.0 * max_range_m * std::sin(angle / 2.0);
}

constexpr size_t kMinSourcePoints = 10;

// One measured point per voxel: the first in the scan's order. Not the centroid (ego_motion.h's
// VoxelDownsample): a centroid of a ring's arc lies inside the arc, towards the sensor that saw
// it, so that a scan's centroids and the map's, seen from an earlier place, agree best with too
// little motion.
std::vector<Eigen::Vector3f> FirstPointPerVoxel(const std::vector<Eigen::Vector3f>& points,
                                                double voxel_m) {
  absl::flat_hash_set<Eigen::Vector3i, VoxelKeyHash> seen;
  seen.reserve(points.size());
  std::vector<Eigen::Vector3f> out;
  const double inv = 1.0 / voxel_m;
  for (const Eigen::Vector3f& p : points) {
    if (seen.insert((p.cast<double>() * inv).array().floor().cast<int>()).second) out.push_back(p);
  }
  return out;
}

}  // namespace

absl::Status OdometryOptions::Validate() const {
  const auto bad = [](const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat("odometry: ", what));
  };
  if (!(max_range_m > 0) || !(min_range_m >= 0) || !(min_range_m < max_range_m))
    return bad("the ranges must satisfy 0 <= min_range_m < max_range_m");
  if (!(voxel_m >= 0.01 && voxel_m <= 100)) return bad("voxel_m must lie in [0.01, 100]");
  if (max_points_per_voxel < 1 || max_points_per_voxel > 1000)
    return bad("max_points_per_voxel must lie in [1, 1000]");
  if (!(initial_threshold_m > 0) || !(min_motion_m >= 0))
    return bad("initial_threshold_m must be > 0 and min_motion_m >= 0");
  if (max_iterations < 1 || !(converged_step > 0))
    return bad("max_iterations and converged_step must be positive");
  if (max_unconverged_scans < 0) return bad("max_unconverged_scans must be >= 0");
  if (!(min_inlier_share >= 0 && min_inlier_share <= 1))
    return bad("min_inlier_share must lie in [0, 1]");
  if (!(restart_guess_below >= 0 && restart_guess_below <= 1))
    return bad("restart_guess_below must lie in [0, 1]");
  if (threads < 0) return bad("threads must be >= 0");
  return absl::OkStatus();
}

ScanOdometry::ScanOdometry(OdometryOptions options)
    : options_(options), map_(options.voxel_m, options.max_range_m, options.max_points_per_voxel) {}

void ScanOdometry::Reset() {
  map_.Clear();
  frames_ = 0;
  pose_ = last_motion_ = Pose::Identity();
  unconverged_scans_ = 0;
  last_share_ = 0.0;
  deviation_sse_ = 0.0;
  deviation_samples_ = 0;
}

double ScanOdometry::threshold_m() const {
  // The initial threshold counts as the first sample.
  const double initial = options_.initial_threshold_m;
  return std::sqrt((initial * initial + deviation_sse_) / (1 + deviation_samples_));
}

int ScanOdometry::Correspondences(const std::vector<Eigen::Vector3f>& source, const Pose& pose,
                                  double threshold) const {
  const double max_sq = 9.0 * threshold * threshold;
  constexpr int kBlocks = 8;
  const int64_t n = static_cast<int64_t>(source.size());
  int found[kBlocks] = {};
  internal::ParallelFor(kBlocks, options_.threads, 1, [&](int64_t first, int64_t last, int) {
    for (int64_t block = first; block < last; ++block) {
      for (int64_t i = n * block / kBlocks; i < n * (block + 1) / kBlocks; ++i) {
        Eigen::Vector3d nearest;
        double sq = 0;
        found[block] +=
            map_.Nearest(pose * source[i].cast<double>(), &nearest, &sq, nullptr, max_sq);
      }
    }
  });
  int total = 0;
  for (const int f : found) total += f;
  return total;
}

Pose ScanOdometry::Align(const std::vector<Eigen::Vector3f>& source, const Pose& guess,
                         double threshold, int min_first_correspondences, OdometryStep* step,
                         bool* poor_start) const {
  *poor_start = false;
  const double max_sq = 9.0 * threshold * threshold;  // correspondences within 3 sigma
  const double kernel = threshold;
  const bool plane = options_.point_to_plane;
  Pose T = guess;
  struct Sums {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    int used = 0;
  };
  constexpr int kBlocks = 8;  // fixed, so that the sums do not depend on the threads
  const int64_t n = static_cast<int64_t>(source.size());
  for (int it = 0; it < options_.max_iterations; ++it) {
    Sums partial[kBlocks];
    internal::ParallelFor(kBlocks, options_.threads, 1, [&](int64_t first, int64_t last, int) {
      for (int64_t block = first; block < last; ++block) {
        Sums& s = partial[block];
        for (int64_t i = n * block / kBlocks; i < n * (block + 1) / kBlocks; ++i) {
          const Eigen::Vector3d q = T * source[i].cast<double>();
          Eigen::Vector3d nearest, normal = Eigen::Vector3d::Zero();
          double sq = 0;
          if (!map_.Nearest(q, &nearest, &sq, plane ? &normal : nullptr, max_sq)) continue;
          ++s.used;
          if (normal.squaredNorm() > 0) {
            const double r = normal.dot(q - nearest);
            Eigen::Matrix<double, 6, 1> J;
            J.head<3>() = normal;
            J.tail<3>() = q.cross(normal);
            const double w = kernel * kernel / ((kernel + r * r) * (kernel + r * r));
            s.H.noalias() += w * J * J.transpose();
            s.g.noalias() += w * J * r;
            continue;
          }
          const Eigen::Vector3d r = q - nearest;
          Eigen::Matrix<double, 3, 6> J;
          J.leftCols<3>().setIdentity();
          J.rightCols<3>() = -Skew(q);
          const double w = kernel * kernel / ((kernel + sq) * (kernel + sq));
          s.H.noalias() += w * J.transpose() * J;
          s.g.noalias() += w * J.transpose() * r;
        }
      }
    });
    Sums total;
    for (const Sums& s : partial) {
      total.H += s.H;
      total.g += s.g;
      total.used += s.used;
    }
    step->iterations = it + 1;
    step->correspondences = total.used;
    if (it == 0 && total.used < min_first_correspondences) {
      *poor_start = true;
      return guess;
    }
    if (total.used < 6) break;
    const Eigen::Matrix<double, 6, 1> delta = total.H.ldlt().solve(-total.g);
    if (!delta.allFinite()) break;
    T = RigidUpdate(delta) * T;
    if (delta.norm() < options_.converged_step) {
      step->converged = true;
      break;
    }
  }
  step->registered = step->correspondences >= 6;
  return step->registered ? T : guess;
}

OdometryStep ScanOdometry::Register(const PointCloud& scan) {
  const double min_sq = options_.min_range_m * options_.min_range_m;
  const double max_sq = options_.max_range_m * options_.max_range_m;
  std::vector<Eigen::Vector3f> kept;
  kept.reserve(scan.points.size());
  for (const Eigen::Vector3f& p : scan.points) {
    const double sq = p.cast<double>().squaredNorm();
    if (p.allFinite() && sq >= min_sq && sq <= max_sq) kept.push_back(p);
  }
  // The map takes the scan at half a voxel; registration uses a coarser copy.
  const std::vector<Eigen::Vector3f> frame = FirstPointPerVoxel(kept, 0.5 * options_.voxel_m);
  const std::vector<Eigen::Vector3f> source = FirstPointPerVoxel(frame, 1.5 * options_.voxel_m);
  const Pose guess = Orthonormalized(pose_ * last_motion_);
  Pose guess_used = guess;  // the start registration went from
  OdometryStep step;
  step.pose = guess;
  ++frames_;
  if (source.size() < kMinSourcePoints) {
    pose_ = guess;
    return step;
  }
  if (map_.empty()) {
    step.registered = true;
  } else {
    const double threshold = threshold_m();
    const double points = static_cast<double>(source.size());
    const int expected = static_cast<int>(options_.restart_guess_below * last_share_ * points);
    bool poor_start = false;
    step.pose = Orthonormalized(Align(source, guess, threshold, expected, &step, &poor_start));
    if (poor_start) {
      // Too few points agree with the constant-velocity guess: start from the likeliest of it,
      // standing still and the motion reversed.
      const Pose standing = Orthonormalized(pose_);
      const Pose reversed = Orthonormalized(pose_ * last_motion_.inverse());
      Pose start = guess;
      int best = step.correspondences;
      for (const auto& [pose, kind] : {std::pair{standing, OdometryStep::Start::kStanding},
                                       std::pair{reversed, OdometryStep::Start::kReversed}}) {
        const int agree = Correspondences(source, pose, threshold);
        if (agree > best) best = agree, start = pose, step.start = kind;
      }
      const int tried = step.iterations;
      step.pose = Orthonormalized(Align(source, start, threshold, 0, &step, &poor_start));
      step.iterations += tried;
      guess_used = start;
    }
    unconverged_scans_ = step.converged ? 0 : unconverged_scans_ + 1;
    const bool lost =
        step.correspondences < options_.min_inlier_share * static_cast<double>(source.size()) ||
        (options_.max_unconverged_scans > 0 &&
         unconverged_scans_ >= options_.max_unconverged_scans);
    if (lost) {
      Reset();
      frames_ = 1;
      step = OdometryStep{};
      step.registered = step.restarted = true;
      map_.Update(frame, Pose::Identity());
      return step;
    }
    last_share_ = step.correspondences / points;
    // How far the start was off: the adaptive threshold scales with it, and a start other than
    // constant velocity's is taken where that one would have been far off.
    const double deviation = DeviationOf(guess_used.inverse() * step.pose, options_.max_range_m);
    if (deviation > options_.min_motion_m) {
      deviation_sse_ += deviation * deviation;
      ++deviation_samples_;
    }
    last_motion_ = Orthonormalized(pose_.inverse() * step.pose);
  }
  map_.Update(frame, step.pose);
  pose_ = step.pose;
  return step;
}

std::vector<Pose> OdometryPoses(const std::vector<PointCloud>& scans,
                                const OdometryOptions& options) {
  ScanOdometry odometry(options);
  std::vector<Pose> poses;
  poses.reserve(scans.size());
  for (const PointCloud& scan : scans) poses.push_back(odometry.Register(scan).pose);
  return poses;
}

}  // namespace lidarcast
