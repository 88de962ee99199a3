#include "lidarcast/predict/window_motion.h"

#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/geometry/scan_odometry.h"

namespace lidarcast {

absl::Status CheckWindow(const PredictorInput& in, const RangeProjector& projector) {
  const size_t pixels = static_cast<size_t>(projector.height()) * projector.width();
  if (in.past_ranges.size() < 2)
    return absl::InvalidArgumentError("a window needs at least 2 past frames");
  if (in.past_ranges.size() > 100)
    return absl::InvalidArgumentError("a window holds at most 100 past frames");
  for (const auto& r : in.past_ranges) {
    if (r.size() != pixels)
      return absl::InvalidArgumentError(
          absl::StrCat("past range images must hold ", pixels, " pixels"));
  }
  if (!in.past_poses.empty() && in.past_poses.size() != in.past_ranges.size()) {
    return absl::InvalidArgumentError("give one pose per past frame or none");
  }
  return absl::OkStatus();
}

namespace {

// The motion m with m^k = motion, for k >= 1: the rotation's angle divided by k about the same
// axis, and the translation t_k that k steps of (R_k, t_k) add up to:
// (I + R_k + ... + R_k^(k-1)) t_k = t.
Pose EvenRoot(const Pose& motion, int k) {
  if (k <= 1) return motion;
  const Eigen::AngleAxisd whole(motion.linear());
  const Eigen::Matrix3d r = Eigen::AngleAxisd(whole.angle() / k, whole.axis()).toRotationMatrix();
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero(), power = Eigen::Matrix3d::Identity();
  for (int i = 0; i < k; ++i, power = power * r) sum += power;
  Pose root = Pose::Identity();
  root.linear() = r;
  root.translation() = sum.colPivHouseholderQr().solve(motion.translation());
  return root;
}

}  // namespace

Pose PosePower(const Pose& motion, int k) {
  Pose out = Pose::Identity();
  for (int i = 0; i < k; ++i) out = out * motion;
  return out;
}

Pose WindowMotion::LastInFuture(int k) const { return PosePower(last_motion, k).inverse(); }

WindowMotion StillWindow(size_t past_frames) {
  WindowMotion m;
  m.past_in_last.assign(past_frames, Pose::Identity());
  return m;
}

absl::StatusOr<WindowMotion> EstimateWindowMotion(const PredictorInput& in,
                                                  const std::vector<PointCloud>& clouds,
                                                  const IcpOptions& icp) {
  const size_t p = clouds.size();
  if (p < 2) return absl::InvalidArgumentError("a window needs at least 2 past frames");
  WindowMotion m;
  m.past_in_last.resize(p);
  if (in.past_poses.size() != p && icp.newest_pair_only) {
    size_t previous = p - 2;
    while (previous > 0 && clouds[previous].size() == 0) --previous;
    LIDARCAST_ASSIGN_OR_RETURN(
        IcpResult r, EstimateMotionIcp(clouds[p - 1], clouds[previous], Pose::Identity(), icp));
    m.last_motion = EvenRoot(r.motion, static_cast<int>(p - 1 - previous));
    for (size_t j = 0; j < p; ++j)
      m.past_in_last[j] = PosePower(m.last_motion.inverse(), static_cast<int>(p - 1 - j));
    return m;
  }
  std::vector<Pose> poses = in.past_poses;
  if (poses.size() != p) {
    OdometryOptions odometry;
    odometry.threads = icp.threads;
    poses = OdometryPoses(clouds, odometry);
  }
  m.last_motion = RelativeMotion(poses[p - 2], poses[p - 1]);
  for (size_t j = 0; j < p; ++j) m.past_in_last[j] = RelativeMotion(poses[p - 1], poses[j]);
  return m;
}

}  // namespace lidarcast
