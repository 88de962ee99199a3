#include "lidarcast/predict/fusion_candidates.h"

#include <algorithm>
#include <cmath>

#include "lidarcast/base/parallel_for.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/model/fusion_selector.h"
#include "lidarcast/predict/window_motion.h"

namespace lidarcast {
namespace {

float LogRange(float r) { return r > 0 ? std::log(std::max(r, 0.1f)) : 0.0f; }

float Relative(float a, float b) {
  if (a <= 0 || b <= 0) return 0.0f;
  return std::clamp((a - b) / std::max(b, 0.1f), -2.0f, 2.0f);
}

// Share of the 3 x 3 neighbourhood (columns wrap around, rows do not) with a point.
std::vector<float> NeighbourShare(const std::vector<float>& range, int h, int w) {
  std::vector<float> out(range.size(), 0.0f);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      int n = 0;
      for (int dv = -1; dv <= 1; ++dv) {
        const int vv = v + dv;
        if (vv < 0 || vv >= h) continue;
        const float* row = range.data() + static_cast<size_t>(vv) * w;
        n += (row[u == 0 ? w - 1 : u - 1] > 0) + (row[u] > 0) + (row[u == w - 1 ? 0 : u + 1] > 0);
      }
      out[static_cast<size_t>(v) * w + u] = n / 9.0f;
    }
  }
  return out;
}

}  // namespace

absl::StatusOr<WindowCandidates> RenderFusionCandidates(const PredictorInput& in,
                                                        const RangeProjector& projector, int future,
                                                        const IcpOptions& icp) {
  const size_t pixels = static_cast<size_t>(projector.height()) * projector.width();
  LIDARCAST_RETURN_IF_ERROR(CheckWindow(in, projector));
  const size_t p = in.past_ranges.size();
  std::vector<PointCloud> clouds;
  for (const auto& r : in.past_ranges) clouds.push_back(projector.Reproject(r));
  WindowCandidates out;
  out.past_frames = static_cast<int>(p);
  out.newest = &in.past_ranges.back();
  absl::StatusOr<WindowMotion> estimated = EstimateWindowMotion(in, clouds, icp);
  const WindowMotion motion = estimated.ok() ? *std::move(estimated) : StillWindow(p);
  out.motion = motion.last_motion;
  ProjectionOptions po;
  po.with_attributes = false;
  po.drop_outside_fov = true;
  // The steps side by side: each moves and projects every past scan once.
  out.steps.resize(future);
  internal::ParallelFor(future, 0, 1, [&](int64_t begin, int64_t end, int) {
    std::vector<std::vector<float>> renders(p);
    for (int64_t step = begin; step < end; ++step) {
      const Pose last_in_future = motion.LastInFuture(static_cast<int>(step) + 1);
      for (size_t j = 0; j < p; ++j) {
        renders[j] =
            projector.Project(Transformed(clouds[j], last_in_future * motion.past_in_last[j]), po)
                .range;
      }
      StepCandidates& s = out.steps[step];
      s.constant_velocity = renders[p - 1];
      s.ray_tracing.assign(pixels, -1.0f);
      s.ray_tracing_source.assign(pixels, -1);
      s.agreeing.assign(pixels, 0);
      s.covering.assign(pixels, 0);
      for (size_t i = 0; i < pixels; ++i) {
        float best = -1.0f;
        int source = -1, covering = 0;
        for (size_t j = 0; j < p; ++j) {
          const float r = renders[j][i];
          if (r <= 0) continue;
          ++covering;
          if (best < 0 || r < best) best = r, source = static_cast<int>(j);
        }
        if (source < 0) continue;
        int agreeing = 0;
        for (size_t j = 0; j < p; ++j) {
          const float r = renders[j][i];
          agreeing += r > 0 && std::abs(r - best) < 0.05f * best + 0.1f;
        }
        s.ray_tracing[i] = best;
        s.ray_tracing_source[i] = static_cast<int8_t>(source);
        s.agreeing[i] = static_cast<uint8_t>(agreeing);
        s.covering[i] = static_cast<uint8_t>(covering);
      }
    }
  });
  return out;
}

void FusionFeatures(const WindowCandidates& c, int step, const RangeProjector& projector,
                    std::vector<float>* features) {
  const int h = projector.height(), w = projector.width();
  const size_t pixels = static_cast<size_t>(h) * w;
  const StepCandidates& s = c.steps[step];
  const std::vector<float>& u = *c.newest;
  const std::vector<Eigen::Vector3f>& dirs = projector.PixelDirections(PixelAnchor::kCenter);
  const std::vector<float> cv_share = NeighbourShare(s.constant_velocity, h, w);
  const std::vector<float> rt_share = NeighbourShare(s.ray_tracing, h, w);
  const float inv_p = 1.0f / static_cast<float>(c.past_frames);
  const float step_feature = static_cast<float>(step + 1) / static_cast<float>(c.steps.size());
  const float speed = static_cast<float>(c.motion.translation().norm());
  const Eigen::Matrix3d r = c.motion.rotation();
  const float yaw = static_cast<float>(std::abs(std::atan2(r(1, 0), r(0, 0))) * 10.0);
  features->resize(pixels * kFusionFeatures);
  for (size_t i = 0; i < pixels; ++i) {
    const float cv = s.constant_velocity[i], rt = s.ray_tracing[i], nu = u[i];
    float* f = features->data() + i * kFusionFeatures;
    f[0] = cv > 0;
    f[1] = rt > 0;
    f[2] = nu > 0;
    f[3] = LogRange(cv);
    f[4] = LogRange(rt);
    f[5] = LogRange(nu);
    f[6] = Relative(cv, rt);
    f[7] = Relative(nu, rt);
    f[8] = Relative(nu, cv);
    f[9] = (s.ray_tracing_source[i] + 1) * inv_p;
    f[10] = s.agreeing[i] * inv_p;
    f[11] = s.covering[i] * inv_p;
    f[12] = static_cast<float>(i / w) / static_cast<float>(h);
    f[13] = dirs[i].z() * std::max(rt, 0.0f);
    f[14] = dirs[i].z() * std::max(nu, 0.0f);
    f[15] = cv_share[i];
    f[16] = rt_share[i];
    f[17] = step_feature;
    f[18] = speed;
    f[19] = yaw;
  }
}

}  // namespace lidarcast
