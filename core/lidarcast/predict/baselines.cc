#include "lidarcast/predict/baselines.h"

#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"

namespace lidarcast {
namespace {

PointCloud Transformed(const PointCloud& cloud, const Pose& pose) {
  PointCloud out;
  out.points.reserve(cloud.size());
  const Eigen::Isometry3f t = pose.cast<float>();
  for (const Eigen::Vector3f& p : cloud.points) out.points.push_back(t * p);
  return out;
}

Pose Power(const Pose& motion, int k) {
  Pose out = Pose::Identity();
  for (int i = 0; i < k; ++i) out = out * motion;
  return out;
}

}  // namespace

const char* BaselineName(BaselineKind kind) {
  switch (kind) {
    case BaselineKind::kIdentity:
      return "identity";
    case BaselineKind::kConstantVelocity:
      return "constant_velocity";
    case BaselineKind::kRayTracing:
      return "ray_tracing";
  }
  return "unknown";
}

BaselinePredictor::BaselinePredictor(BaselineKind kind, const RangeProjector& projector,
                                     int future_frames, IcpOptions icp)
    : kind_(kind), projector_(projector), future_(future_frames), icp_(icp) {}

absl::StatusOr<Pose> BaselinePredictor::LastMotion(const PredictorInput& in,
                                                   const std::vector<PointCloud>& clouds) const {
  const size_t p = clouds.size();
  if (in.past_poses.size() == p) return RelativeMotion(in.past_poses[p - 2], in.past_poses[p - 1]);
  LIDARCAST_ASSIGN_OR_RETURN(
      IcpResult icp, EstimateMotionIcp(clouds[p - 1], clouds[p - 2], Pose::Identity(), icp_));
  return icp.motion;
}

absl::StatusOr<PredictorOutput> BaselinePredictor::Predict(const PredictorInput& in) const {
  const size_t pixels = static_cast<size_t>(projector_.height()) * projector_.width();
  if (in.past_ranges.size() < 2)
    return absl::InvalidArgumentError("baselines need at least 2 past frames");
  for (const auto& r : in.past_ranges) {
    if (r.size() != pixels)
      return absl::InvalidArgumentError(
          absl::StrCat("past range images must hold ", pixels, " pixels"));
  }
  if (!in.past_poses.empty() && in.past_poses.size() != in.past_ranges.size()) {
    return absl::InvalidArgumentError("give one pose per past frame or none");
  }
  std::vector<PointCloud> clouds;
  for (const auto& r : in.past_ranges) clouds.push_back(projector_.Reproject(r));
  PredictorOutput out;
  ProjectionOptions po;
  po.with_attributes = false;
  po.drop_outside_fov = true;  // moved points below the lowest beam are not where it looks
  if (kind_ == BaselineKind::kIdentity) {
    for (int k = 0; k < future_; ++k) out.ranges.push_back(in.past_ranges.back());
  } else {
    absl::StatusOr<Pose> motion = LastMotion(in, clouds);
    if (!motion.ok()) return motion.status();
    // Pose of past frame j in the last frame's coordinates (from the poses, or by chaining the
    // constant motion backwards when there are none).
    const size_t p = clouds.size();
    std::vector<Pose> past_in_last(p, Pose::Identity());
    for (size_t j = 0; j < p; ++j) {
      past_in_last[j] = in.past_poses.size() == p
                            ? RelativeMotion(in.past_poses[p - 1], in.past_poses[j])
                            : Power(motion->inverse(), static_cast<int>(p - 1 - j));
    }
    for (int k = 1; k <= future_; ++k) {
      const Pose last_in_future = Power(*motion, k).inverse();
      PointCloud merged;
      if (kind_ == BaselineKind::kConstantVelocity) {
        merged = Transformed(clouds.back(), last_in_future);
      } else {
        for (size_t j = 0; j < p; ++j) {
          const PointCloud moved = Transformed(clouds[j], last_in_future * past_in_last[j]);
          merged.points.insert(merged.points.end(), moved.points.begin(), moved.points.end());
        }
      }
      out.ranges.push_back(projector_.Project(merged, po).range);
    }
  }
  for (const auto& r : out.ranges) {
    std::vector<float> m(pixels);
    for (size_t i = 0; i < pixels; ++i) m[i] = r[i] > 0 ? 1.0f : 0.0f;
    out.mask_prob.push_back(std::move(m));
  }
  return out;
}

}  // namespace lidarcast
