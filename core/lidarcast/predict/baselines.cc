#include "lidarcast/predict/baselines.h"

#include "lidarcast/base/status_macros.h"
#include "lidarcast/predict/window_motion.h"

namespace lidarcast {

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

absl::StatusOr<PredictorOutput> BaselinePredictor::Predict(const PredictorInput& in) const {
  const size_t pixels = static_cast<size_t>(projector_.height()) * projector_.width();
  LIDARCAST_RETURN_IF_ERROR(CheckWindow(in, projector_));
  PredictorOutput out;
  if (kind_ == BaselineKind::kIdentity) {
    for (int k = 0; k < future_; ++k) out.ranges.push_back(in.past_ranges.back());
  } else {
    std::vector<PointCloud> clouds;
    for (const auto& r : in.past_ranges) clouds.push_back(projector_.Reproject(r));
    LIDARCAST_ASSIGN_OR_RETURN(const WindowMotion motion, EstimateWindowMotion(in, clouds, icp_));
    ProjectionOptions po;
    po.with_attributes = false;
    po.drop_outside_fov = true;  // moved points below the lowest beam are not where it looks
    const size_t p = clouds.size();
    for (int k = 1; k <= future_; ++k) {
      const Pose last_in_future = motion.LastInFuture(k);
      std::vector<const PointCloud*> moved;
      std::vector<Eigen::Isometry3f> transforms;
      if (kind_ == BaselineKind::kConstantVelocity) {
        moved.push_back(&clouds.back());
        transforms.push_back(last_in_future.cast<float>());
      } else {
        for (size_t j = 0; j < p; ++j) {
          moved.push_back(&clouds[j]);
          transforms.push_back((last_in_future * motion.past_in_last[j]).cast<float>());
        }
      }
      out.ranges.push_back(projector_.ProjectMovedRanges(moved, transforms, po));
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
