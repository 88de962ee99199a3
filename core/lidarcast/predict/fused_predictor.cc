#include "lidarcast/predict/fused_predictor.h"

#include <algorithm>
#include <limits>

#include "lidarcast/base/parallel_for.h"
#include "lidarcast/base/status_macros.h"

namespace lidarcast {
namespace {

// A dense layer with its weight stored inputs x outputs, so that the innermost loop runs over
// contiguous outputs (vectorised).
struct TransposedLayer {
  int inputs = 0;
  int outputs = 0;
  std::vector<float> weight;
  std::vector<float> bias;
};

// As in range_projector.cc: the ifunc resolver of target_clones cannot run under ThreadSanitizer.
#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define LIDARCAST_SELECTOR_CLONES
#endif
#endif
#ifndef LIDARCAST_SELECTOR_CLONES
#define LIDARCAST_SELECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#endif

// y = W^T a + bias for two rows at once (twice the independent sums in flight, each weight
// loaded once for both), W stored inputs x outputs. With the output count known at compile
// time (the shipped selector's 32, and the 4 logits; 16 compiled this way ran slower than the loop
// below) the sums stay in vector registers.
template <int kOut>
__attribute__((always_inline)) inline void DenseFixed(const TransposedLayer& layer, const float* a0,
                                                      const float* a1, float* y0, float* y1) {
  float acc0[kOut], acc1[kOut];
  for (int o = 0; o < kOut; ++o) acc0[o] = acc1[o] = layer.bias[o];
  const float* w = layer.weight.data();
  for (int i = 0; i < layer.inputs; ++i, w += kOut) {
    const float x0 = a0[i], x1 = a1[i];
    for (int o = 0; o < kOut; ++o) {
      acc0[o] += x0 * w[o];
      acc1[o] += x1 * w[o];
    }
  }
  for (int o = 0; o < kOut; ++o) y0[o] = acc0[o], y1[o] = acc1[o];
}

__attribute__((always_inline)) inline void Dense(const TransposedLayer& layer, const float* a0,
                                                 const float* a1, float* y0, float* y1) {
  switch (layer.outputs) {
    case 32:
      return DenseFixed<32>(layer, a0, a1, y0, y1);
    case 4:
      return DenseFixed<4>(layer, a0, a1, y0, y1);
    default:
      break;
  }
  const int out = layer.outputs;
  for (int o = 0; o < out; ++o) y0[o] = y1[o] = layer.bias[o];
  for (int i = 0; i < layer.inputs; ++i) {
    const float x0 = a0[i], x1 = a1[i];
    const float* w = layer.weight.data() + static_cast<size_t>(i) * out;
    for (int o = 0; o < out; ++o) y0[o] += x0 * w[o], y1[o] += x1 * w[o];
  }
}

// The selector's choice for each listed row (pixel): the highest logit among the candidates it
// has and "nothing". Cloned for AVX2, chosen at run time; no FMA, so both clones give the same
// logits.
LIDARCAST_SELECTOR_CLONES
void ChooseRows(const std::vector<TransposedLayer>& layers, const float* mean, const float* inv_std,
                int widest, const float* features, const int64_t* rows, int64_t count,
                uint8_t* choices) {
  std::vector<float> a(2 * widest), b(2 * widest);
  for (int64_t n = 0; n < count; n += 2) {
    const int64_t r0 = rows[n], r1 = rows[std::min(n + 1, count - 1)];
    const float* f[2] = {features + r0 * kFusionFeatures, features + r1 * kFusionFeatures};
    for (int k = 0; k < 2; ++k) {
      for (int i = 0; i < kFusionFeatures; ++i) {
        a[k * widest + i] = (f[k][i] - mean[i]) * inv_std[i];
      }
    }
    for (size_t l = 0; l < layers.size(); ++l) {
      Dense(layers[l], a.data(), a.data() + widest, b.data(), b.data() + widest);
      if (l + 1 < layers.size()) {
        for (int o = 0; o < layers[l].outputs; ++o) {
          b[o] = std::max(b[o], 0.0f);
          b[widest + o] = std::max(b[widest + o], 0.0f);
        }
      }
      std::swap(a, b);
    }
    for (int k = 0; k < 2; ++k) {
      const float* logit = a.data() + k * widest;
      int best = kChooseNothing;
      float best_logit = logit[kChooseNothing];
      for (int c = 0; c < kChooseNothing; ++c) {
        if (f[k][c] > 0 && logit[c] > best_logit) best_logit = logit[c], best = c;
      }
      choices[k == 0 ? r0 : r1] = static_cast<uint8_t>(best);
    }
  }
}

}  // namespace

std::vector<uint8_t> SelectFusionChoices(const FusionSelector& selector,
                                         const std::vector<float>& features) {
  const int64_t pixels = static_cast<int64_t>(features.size()) / kFusionFeatures;
  std::vector<uint8_t> choices(pixels, kChooseNothing);
  std::vector<TransposedLayer> layers;
  int widest = kFusionFeatures;
  for (const DenseLayer& l : selector.layers) {
    TransposedLayer t{l.inputs, l.outputs, std::vector<float>(l.weight.size()), l.bias};
    for (int o = 0; o < l.outputs; ++o) {
      for (int i = 0; i < l.inputs; ++i) {
        t.weight[static_cast<size_t>(i) * l.outputs + o] =
            l.weight[static_cast<size_t>(o) * l.inputs + i];
      }
    }
    widest = std::max(widest, l.outputs);
    layers.push_back(std::move(t));
  }
  std::vector<float> inv_std(kFusionFeatures);
  for (int i = 0; i < kFusionFeatures; ++i) inv_std[i] = 1.0f / selector.std[i];
  std::vector<int64_t> rows;  // pixels with at least one candidate
  rows.reserve(pixels);
  for (int64_t i = 0; i < pixels; ++i) {
    const float* f = features.data() + i * kFusionFeatures;
    if (f[0] > 0 || f[1] > 0 || f[2] > 0) rows.push_back(i);
  }
  const int64_t count = static_cast<int64_t>(rows.size());
  // Halves of the rows side by side (an even split keeps the pairs of ChooseRows apart).
  internal::ParallelFor((count + 1) / 2, 0, 4096, [&](int64_t begin, int64_t end, int) {
    const int64_t first = 2 * begin, last = std::min(count, 2 * end);
    ChooseRows(layers, selector.mean.data(), inv_std.data(), widest, features.data(),
               rows.data() + first, last - first, choices.data());
  });
  return choices;
}

std::vector<float> ApplyFusionChoices(const WindowCandidates& c, int step,
                                      const std::vector<uint8_t>& choices) {
  const StepCandidates& s = c.steps[step];
  std::vector<float> out(choices.size(), -1.0f);
  for (size_t i = 0; i < choices.size(); ++i) {
    switch (choices[i]) {
      case kChooseConstantVelocity:
        out[i] = s.constant_velocity[i];
        break;
      case kChooseRayTracing:
        out[i] = s.ray_tracing[i];
        break;
      case kChooseNewest:
        out[i] = (*c.newest)[i];
        break;
      default:
        break;
    }
  }
  return out;
}

FusedPredictor::FusedPredictor(FusionSelector selector, const RangeProjector& projector,
                               int future_frames, IcpOptions icp)
    : selector_(std::move(selector)), projector_(projector), future_(future_frames), icp_(icp) {}

absl::StatusOr<PredictorOutput> FusedPredictor::Predict(const PredictorInput& input) const {
  LIDARCAST_ASSIGN_OR_RETURN(const WindowCandidates candidates,
                             RenderFusionCandidates(input, projector_, future_, icp_));
  return Choose(candidates);
}

PredictorOutput FusedPredictor::Choose(const WindowCandidates& candidates) const {
  PredictorOutput out;
  out.ranges.resize(future_);
  out.mask_prob.resize(future_);
  std::vector<std::vector<float>> features(future_);
  internal::ParallelFor(future_, 0, 1, [&](int64_t begin, int64_t end, int) {
    for (int64_t k = begin; k < end; ++k) {
      FusionFeatures(candidates, static_cast<int>(k), projector_, &features[k]);
    }
  });
  for (int k = 0; k < future_; ++k) {
    out.ranges[k] = ApplyFusionChoices(candidates, k, SelectFusionChoices(selector_, features[k]));
    out.mask_prob[k].resize(out.ranges[k].size());
    for (size_t i = 0; i < out.ranges[k].size(); ++i) {
      out.mask_prob[k][i] = out.ranges[k][i] > 0 ? 1.0f : 0.0f;
    }
  }
  return out;
}

}  // namespace lidarcast
