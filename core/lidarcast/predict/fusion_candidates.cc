#include "lidarcast/predict/fusion_candidates.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <type_traits>

#include "lidarcast/base/parallel_for.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/base/target_clones.h"
#include "lidarcast/model/fusion_selector.h"
#include "lidarcast/predict/window_motion.h"

namespace lidarcast {
namespace {

// Clang refuses an AVX clone that calls the (always inlined) vector helpers below, whose 32-byte
// arguments would change the ABI; its builds (the sanitizers') run the features without clones.
#if defined(__clang__)
#define LIDARCAST_FEATURE_CLONES
#else
#define LIDARCAST_FEATURE_CLONES LIDARCAST_TARGET_CLONES("arch=x86-64-v4", "avx2", "default")
#endif

// Ray tracing one past scan at a time (branch-free, in vector lanes): a pixel keeps the closest
// point, the first scan on ties, and counts the scans with a point.
LIDARCAST_FEATURE_CLONES
void MergeRender(const float* __restrict range, int8_t scan, size_t pixels, float* __restrict best,
                 int8_t* __restrict source, uint8_t* __restrict covering) {
  for (size_t i = 0; i < pixels; ++i) {
    const bool has = range[i] > 0;
    const bool closer = has & ((best[i] < 0) | (range[i] < best[i]));  // no branches
    covering[i] = static_cast<uint8_t>(covering[i] + (has ? 1 : 0));
    best[i] = closer ? range[i] : best[i];
    source[i] = closer ? scan : source[i];
  }
}

// Counts the scans within 5% (+10 cm) of the ray-tracing range.
LIDARCAST_FEATURE_CLONES
void CountAgreeing(const float* __restrict range, const float* __restrict best, size_t pixels,
                   uint8_t* __restrict agreeing) {
  for (size_t i = 0; i < pixels; ++i) {
    const bool agrees = (range[i] > 0) & (std::abs(range[i] - best[i]) < 0.05f * best[i] + 0.1f);
    agreeing[i] = static_cast<uint8_t>(agreeing[i] + (agrees ? 1 : 0));
  }
}

// A block's pixels in vector lanes (GCC vector extensions: AVX2 registers in the AVX2 clone,
// pairs of SSE registers in the other). Helpers are always inlined, so no vector crosses a call.
typedef float Lanes __attribute__((vector_size(kFeatureBlock * sizeof(float))));
typedef int32_t IntLanes __attribute__((vector_size(kFeatureBlock * sizeof(int32_t))));
#define LIDARCAST_LANES_INLINE __attribute__((always_inline)) inline
// GCC notes that such vectors change the ABI of a call without AVX; these helpers are always
// inlined, so no call passes one.
#pragma GCC diagnostic ignored "-Wpsabi"

template <typename T>
LIDARCAST_LANES_INLINE Lanes Load(const T* values) {
  typedef T Narrow __attribute__((vector_size(kFeatureBlock * sizeof(T))));
  Narrow v;
  std::memcpy(&v, values, sizeof(v));
  if constexpr (std::is_same_v<T, float>) {
    return v;
  } else {
    return __builtin_convertvector(v, Lanes);
  }
}
LIDARCAST_LANES_INLINE void Store(Lanes v, float* out) { std::memcpy(out, &v, sizeof(v)); }
LIDARCAST_LANES_INLINE Lanes Splat(float x) { return Lanes{} + x; }
// As std::max and std::min (no NaN reaches them).
LIDARCAST_LANES_INLINE Lanes Max(Lanes a, Lanes b) { return a < b ? b : a; }
LIDARCAST_LANES_INLINE Lanes Min(Lanes a, Lanes b) { return b < a ? b : a; }
LIDARCAST_LANES_INLINE Lanes Present(Lanes r) { return r > 0 ? Splat(1.0f) : Splat(0.0f); }

// Natural logarithm of x >= 0.1 (finite), within 2 ulp of std::log: Cephes' logf.
LIDARCAST_LANES_INLINE Lanes Log(Lanes x) {
  IntLanes bits;
  std::memcpy(&bits, &x, sizeof(bits));
  const IntLanes mantissa_bits = (bits & 0x007fffff) | 0x3f000000;  // mantissa in [0.5, 1)
  Lanes m;
  std::memcpy(&m, &mantissa_bits, sizeof(m));
  const IntLanes low = m < 0.707106781186547524f;  // -1 where true
  const IntLanes exponent = ((bits >> 23) & 0xff) - 126 + low;
  const Lanes t = (low ? m + m : m) - 1.0f;
  const Lanes e = __builtin_convertvector(exponent, Lanes);
  const Lanes z = t * t;
  Lanes y = Splat(7.0376836292e-2f);
  y = y * t - 1.1514610310e-1f;
  y = y * t + 1.1676998740e-1f;
  y = y * t - 1.2420140846e-1f;
  y = y * t + 1.4249322787e-1f;
  y = y * t - 1.6668057665e-1f;
  y = y * t + 2.0000714765e-1f;
  y = y * t - 2.4999993993e-1f;
  y = y * t + 3.3333331174e-1f;
  y = y * t * z;
  y += -2.12194440e-4f * e;
  y += -0.5f * z;
  return t + y + 0.693359375f * e;
}

LIDARCAST_LANES_INLINE Lanes LogRange(Lanes r) {
  return r > 0 ? Log(Max(r, Splat(0.1f))) : Splat(0.0f);
}

LIDARCAST_LANES_INLINE Lanes Relative(Lanes a, Lanes b) {
  const Lanes d = Min(Max((a - b) / Max(b, Splat(0.1f)), Splat(-2.0f)), Splat(2.0f));
  return ((a > 0) & (b > 0)) ? d : Splat(0.0f);
}

// Share of the 3 x 3 neighbourhood (columns wrap around, rows do not) with a point: counts down
// the columns first, then along the rows.
std::vector<float> NeighbourShare(const std::vector<float>& range, int h, int w) {
  std::vector<uint8_t> column(range.size(), 0);
  for (int v = 0; v < h; ++v) {
    uint8_t* out = column.data() + static_cast<size_t>(v) * w;
    for (int dv = -1; dv <= 1; ++dv) {
      const int vv = v + dv;
      if (vv < 0 || vv >= h) continue;
      const float* row = range.data() + static_cast<size_t>(vv) * w;
      for (int u = 0; u < w; ++u) out[u] += row[u] > 0;
    }
  }
  std::vector<float> share(range.size());
  for (int v = 0; v < h; ++v) {
    const uint8_t* c = column.data() + static_cast<size_t>(v) * w;
    float* out = share.data() + static_cast<size_t>(v) * w;
    out[0] = static_cast<float>(c[w - 1] + c[0] + c[w > 1 ? 1 : 0]) / 9.0f;
    for (int u = 1; u + 1 < w; ++u) out[u] = static_cast<float>(c[u - 1] + c[u] + c[u + 1]) / 9.0f;
    if (w > 1) out[w - 1] = static_cast<float>(c[w - 2] + c[w - 1] + c[0]) / 9.0f;
  }
  return share;
}

// What BlockFeatures reads, per pixel.
struct FeatureInputs {
  const float* cv;
  const float* rt;
  const float* newest;
  const int8_t* source;
  const uint8_t* agreeing;
  const uint8_t* covering;
  const Eigen::Vector3f* directions;
  const float* cv_share;
  const float* rt_share;
  float inv_past, step_feature, speed, yaw;
};

// Features of the kFeatureBlock pixels from `first` (feature k of lane l at out[k * kFeatureBlock
// + l]), all but the row.
LIDARCAST_FEATURE_CLONES
void BlockFeatures(const FeatureInputs& in, size_t first, float* __restrict out) {
  constexpr int n = kFeatureBlock;
  const Lanes cv = Load(in.cv + first), rt = Load(in.rt + first), nu = Load(in.newest + first);
  float heights[n];
  for (int l = 0; l < n; ++l) heights[l] = in.directions[first + l].z();
  const Lanes height = Load(heights);
  const Lanes zero = Splat(0.0f);
  Store(Present(cv), out + 0 * n);
  Store(Present(rt), out + 1 * n);
  Store(Present(nu), out + 2 * n);
  Store(LogRange(cv), out + 3 * n);
  Store(LogRange(rt), out + 4 * n);
  Store(LogRange(nu), out + 5 * n);
  Store(Relative(cv, rt), out + 6 * n);
  Store(Relative(nu, rt), out + 7 * n);
  Store(Relative(nu, cv), out + 8 * n);
  Store((Load(in.source + first) + 1.0f) * in.inv_past, out + 9 * n);
  Store(Load(in.agreeing + first) * in.inv_past, out + 10 * n);
  Store(Load(in.covering + first) * in.inv_past, out + 11 * n);
  Store(height * Max(rt, zero), out + 13 * n);
  Store(height * Max(nu, zero), out + 14 * n);
  Store(Load(in.cv_share + first), out + 15 * n);
  Store(Load(in.rt_share + first), out + 16 * n);
  Store(Splat(in.step_feature), out + 17 * n);
  Store(Splat(in.speed), out + 18 * n);
  Store(Splat(in.yaw), out + 19 * n);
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
  // Every past scan moved to every step and projected, the future x P renders side by side.
  std::vector<std::vector<float>> renders(static_cast<size_t>(future) * p);
  // One block per render (and per step below): blocks are handed out as threads free up, so a
  // thread slowed by other work on its core does not hold up the rest.
  const auto render_count = static_cast<int64_t>(renders.size());
  internal::ParallelFor(
      render_count, static_cast<int>(render_count), 1, [&](int64_t begin, int64_t end, int) {
        for (int64_t n = begin; n < end; ++n) {
          const int step = static_cast<int>(n / p);
          const size_t j = static_cast<size_t>(n % p);
          const Eigen::Isometry3f t =
              (motion.LastInFuture(step + 1) * motion.past_in_last[j]).cast<float>();
          const PointCloud* cloud = &clouds[j];
          renders[n] = projector.ProjectMovedRanges({&cloud, 1}, {&t, 1}, po);
        }
      });
  out.steps.resize(future);
  internal::ParallelFor(future, future, 1, [&](int64_t begin, int64_t end, int) {
    for (int64_t step = begin; step < end; ++step) {
      const std::vector<float>* scans = renders.data() + step * p;
      StepCandidates& s = out.steps[step];
      s.newest_in_frame = motion.LastInFuture(static_cast<int>(step) + 1).cast<float>();
      s.constant_velocity = scans[p - 1];
      s.ray_tracing.assign(pixels, -1.0f);
      s.ray_tracing_source.assign(pixels, -1);
      s.agreeing.assign(pixels, 0);
      s.covering.assign(pixels, 0);
      for (size_t j = 0; j < p; ++j) {
        MergeRender(scans[j].data(), static_cast<int8_t>(j), pixels, s.ray_tracing.data(),
                    s.ray_tracing_source.data(), s.covering.data());
      }
      for (size_t j = 0; j < p; ++j) {
        CountAgreeing(scans[j].data(), s.ray_tracing.data(), pixels, s.agreeing.data());
      }
    }
  });
  return out;
}

void KeepNewestWithin(float within_m, const RangeProjector& projector, WindowCandidates* c) {
  if (!(within_m > 0)) return;
  const std::vector<Eigen::Vector3f>& directions = projector.PixelDirections(PixelAnchor::kCenter);
  const std::vector<float>& newest = *c->newest;
  const float within2 = within_m * within_m;
  for (StepCandidates& s : c->steps) {
    s.newest_kept.assign(newest.size(), -1.0f);
    for (size_t i = 0; i < newest.size(); ++i) {
      if (newest[i] <= 0) continue;
      const Eigen::Vector3f point = directions[i] * newest[i];
      if ((s.newest_in_frame * point - point).squaredNorm() <= within2) {
        s.newest_kept[i] = newest[i];
      }
    }
  }
}

StepFeatures::StepFeatures(const WindowCandidates& c, int step, const RangeProjector& projector)
    : step_(c.steps[step]),
      newest_(c.steps[step].Newest(*c.newest)),
      directions_(projector.PixelDirections(PixelAnchor::kCenter)),
      height_(projector.height()),
      width_(projector.width()),
      cv_share_(NeighbourShare(step_.constant_velocity, height_, width_)),
      rt_share_(NeighbourShare(step_.ray_tracing, height_, width_)),
      inv_past_(1.0f / static_cast<float>(c.past_frames)),
      step_feature_(static_cast<float>(step + 1) / static_cast<float>(c.steps.size())),
      speed_(static_cast<float>(c.motion.translation().norm())) {
  const Eigen::Matrix3d r = c.motion.rotation();
  yaw_ = static_cast<float>(std::abs(std::atan2(r(1, 0), r(0, 0))) * 10.0);
}

void StepFeatures::Block(size_t first, float* out) const {
  const size_t n = pixels();
  if (first + kFeatureBlock <= n) {
    BlockFeatures({step_.constant_velocity.data(), step_.ray_tracing.data(), newest_.data(),
                   step_.ray_tracing_source.data(), step_.agreeing.data(), step_.covering.data(),
                   directions_.data(), cv_share_.data(), rt_share_.data(), inv_past_, step_feature_,
                   speed_, yaw_},
                  first, out);
  } else {  // the last, partial block: its pixels, then the last pixel repeated
    float cv[kFeatureBlock], rt[kFeatureBlock], nu[kFeatureBlock], cv_share[kFeatureBlock],
        rt_share[kFeatureBlock];
    int8_t source[kFeatureBlock];
    uint8_t agreeing[kFeatureBlock], covering[kFeatureBlock];
    Eigen::Vector3f directions[kFeatureBlock];
    for (int l = 0; l < kFeatureBlock; ++l) {
      const size_t i = std::min(first + l, n - 1);
      cv[l] = step_.constant_velocity[i];
      rt[l] = step_.ray_tracing[i];
      nu[l] = newest_[i];
      source[l] = step_.ray_tracing_source[i];
      agreeing[l] = step_.agreeing[i];
      covering[l] = step_.covering[i];
      directions[l] = directions_[i];
      cv_share[l] = cv_share_[i];
      rt_share[l] = rt_share_[i];
    }
    BlockFeatures({cv, rt, nu, source, agreeing, covering, directions, cv_share, rt_share,
                   inv_past_, step_feature_, speed_, yaw_},
                  0, out);
  }
  const size_t first_row = first / width_;
  const size_t last_row = (std::min(first + kFeatureBlock, n) - 1) / width_;
  for (int l = 0; l < kFeatureBlock; ++l) {
    const size_t row = first_row == last_row ? first_row : std::min(first + l, n - 1) / width_;
    out[12 * kFeatureBlock + l] = static_cast<float>(row) / static_cast<float>(height_);
  }
}

void FusionFeatures(const WindowCandidates& c, int step, const RangeProjector& projector,
                    std::vector<float>* features) {
  const StepFeatures step_features(c, step, projector);
  features->resize(step_features.pixels() * kFusionFeatures);
  float block[kFusionFeatures * kFeatureBlock];
  for (size_t first = 0; first < step_features.pixels(); first += kFeatureBlock) {
    step_features.Block(first, block);
    for (size_t l = 0; l < std::min<size_t>(kFeatureBlock, step_features.pixels() - first); ++l) {
      float* f = features->data() + (first + l) * kFusionFeatures;
      for (int k = 0; k < kFusionFeatures; ++k) f[k] = block[k * kFeatureBlock + l];
    }
  }
}

}  // namespace lidarcast
