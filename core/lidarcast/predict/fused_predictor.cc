#include "lidarcast/predict/fused_predictor.h"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <optional>

#include "lidarcast/base/parallel_for.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/base/target_clones.h"

namespace lidarcast {
namespace {

#define LIDARCAST_SELECTOR_CLONES LIDARCAST_TARGET_CLONES("arch=x86-64-v3", "default")

// The selector runs on blocks of kBlock pixels, one pixel per lane: a block's features are
// stored feature-major (x[k] holds feature k of every pixel), so each weight is broadcast once
// per block and the sums of kBlock pixels advance together.
constexpr int kBlock = kFeatureBlock;
typedef float Lanes __attribute__((vector_size(kBlock * sizeof(float))));

// Outputs [first, first + J) of a layer (weight row-major, outputs x inputs) for one block; the
// J sums stay in registers. Summed in input order from the bias, as a scalar loop would.
template <int J>
__attribute__((always_inline)) inline void DenseOutputs(const DenseLayer& layer, int first,
                                                        bool relu, const Lanes* x, Lanes* y) {
  Lanes acc[J];
  for (int j = 0; j < J; ++j) acc[j] = Lanes{} + layer.bias[first + j];
  const float* w = layer.weight.data() + static_cast<size_t>(first) * layer.inputs;
  for (int i = 0; i < layer.inputs; ++i) {
    const Lanes xi = x[i];
    for (int j = 0; j < J; ++j) acc[j] += w[j * layer.inputs + i] * xi;
  }
  const Lanes zero{};
  for (int j = 0; j < J; ++j) y[first + j] = relu ? (acc[j] > zero ? acc[j] : zero) : acc[j];
}

__attribute__((always_inline)) inline void DenseBlock(const DenseLayer& layer, bool relu,
                                                      const Lanes* x, Lanes* y) {
  int o = 0;
  for (; o + 8 <= layer.outputs; o += 8) DenseOutputs<8>(layer, o, relu, x, y);
  if (o + 4 <= layer.outputs) DenseOutputs<4>(layer, o, relu, x, y), o += 4;
  if (o + 2 <= layer.outputs) DenseOutputs<2>(layer, o, relu, x, y), o += 2;
  if (o < layer.outputs) DenseOutputs<1>(layer, o, relu, x, y);
}

// The choices of one block: x holds its kFusionFeatures raw features (feature-major), scratch
// room for two of the widest layer's outputs. A candidate a pixel lacks is never chosen. Cloned
// for x86-64-v3 (AVX2 with FMA, 8% faster here) and chosen at run time; a CPU without it rounds
// the logits differently in the last bit.
LIDARCAST_SELECTOR_CLONES
void ChooseBlock(const FusionSelector& selector, const Lanes* inv_std, Lanes* x, Lanes* scratch,
                 int widest, uint8_t* choices) {
  const Lanes present[3] = {x[0], x[1], x[2]};
  Lanes* in = scratch;
  for (int k = 0; k < kFusionFeatures; ++k) in[k] = (x[k] - selector.mean[k]) * inv_std[k];
  Lanes* out = scratch + widest;
  for (size_t l = 0; l < selector.layers.size(); ++l) {
    DenseBlock(selector.layers[l], l + 1 < selector.layers.size(), in, out);
    std::swap(in, out);
  }
  for (int p = 0; p < kBlock; ++p) {
    int best = kChooseNothing;
    float best_logit = in[kChooseNothing][p];
    for (int c = 0; c < kChooseNothing; ++c) {
      if (present[c][p] > 0 && in[c][p] > best_logit) best_logit = in[c][p], best = c;
    }
    choices[p] = static_cast<uint8_t>(best);
  }
}

// The selector's weights and scratch room for one thread: a block's raw features go in
// features() (feature-major), Choose() gives the block's choices.
class BlockSelector {
 public:
  explicit BlockSelector(const FusionSelector& selector) : selector_(selector) {
    for (const DenseLayer& l : selector.layers) widest_ = std::max(widest_, l.outputs);
    // Room for two layers' outputs, aligned by hand (a std::vector<Lanes> would drop the
    // vector type's alignment).
    storage_.resize((2 * static_cast<size_t>(widest_) + 1) * kBlock);
    const auto address = reinterpret_cast<uintptr_t>(storage_.data());
    const uintptr_t aligned = (address + sizeof(Lanes) - 1) / sizeof(Lanes) * sizeof(Lanes);
    scratch_ = reinterpret_cast<Lanes*>(aligned);  // NOLINT(performance-no-int-to-ptr)
    for (int k = 0; k < kFusionFeatures; ++k) inv_std_[k] = Lanes{} + 1.0f / selector.std[k];
  }

  float* features() { return reinterpret_cast<float*>(x_); }
  void Choose(uint8_t* choices) {
    ChooseBlock(selector_, inv_std_, x_, scratch_, widest_, choices);
  }

 private:
  const FusionSelector& selector_;
  int widest_ = kFusionFeatures;
  Lanes inv_std_[kFusionFeatures];
  Lanes x_[kFusionFeatures];
  std::vector<float> storage_;
  Lanes* scratch_ = nullptr;
};

}  // namespace

std::vector<uint8_t> SelectFusionChoices(const FusionSelector& selector,
                                         const std::vector<float>& features) {
  const int64_t pixels = static_cast<int64_t>(features.size()) / kFusionFeatures;
  std::vector<uint8_t> choices(pixels, kChooseNothing);
  internal::ParallelFor(pixels, 0, 16384, [&](int64_t begin, int64_t end, int) {
    BlockSelector blocks(selector);
    float* x = blocks.features();
    int64_t pending[kBlock];
    int filled = 0;
    const auto run = [&] {
      for (int l = filled; l < kBlock; ++l) {  // pad with the first pixel
        for (int k = 0; k < kFusionFeatures; ++k) x[k * kBlock + l] = x[k * kBlock];
      }
      uint8_t block_choices[kBlock];
      blocks.Choose(block_choices);
      for (int l = 0; l < filled; ++l) choices[pending[l]] = block_choices[l];
      filled = 0;
    };
    for (int64_t i = begin; i < end; ++i) {  // pixels with a candidate, gathered in blocks
      const float* f = features.data() + i * kFusionFeatures;
      if (!(f[0] > 0 || f[1] > 0 || f[2] > 0)) continue;
      for (int k = 0; k < kFusionFeatures; ++k) x[k * kBlock + filled] = f[k];
      pending[filled] = i;
      if (++filled == kBlock) run();
    }
    if (filled > 0) run();
  });
  return choices;
}

float ChosenRange(const WindowCandidates& c, const StepCandidates& s, size_t i, uint8_t choice) {
  switch (choice) {
    case kChooseConstantVelocity:
      return s.constant_velocity[i];
    case kChooseRayTracing:
      return s.ray_tracing[i];
    case kChooseNewest:
      return (*c.newest)[i];
    default:
      return -1.0f;
  }
}

std::vector<float> ApplyFusionChoices(const WindowCandidates& c, int step,
                                      const std::vector<uint8_t>& choices) {
  const StepCandidates& s = c.steps[step];
  std::vector<float> out(choices.size(), -1.0f);
  for (size_t i = 0; i < choices.size(); ++i) out[i] = ChosenRange(c, s, i, choices[i]);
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
  std::vector<std::optional<StepFeatures>> steps(future_);
  internal::ParallelFor(future_, 0, 1, [&](int64_t begin, int64_t end, int) {
    for (int64_t k = begin; k < end; ++k) {
      steps[k].emplace(candidates, static_cast<int>(k), projector_);
      out.ranges[k].assign(steps[k]->pixels(), -1.0f);
      out.mask_prob[k].assign(steps[k]->pixels(), 0.0f);
    }
  });
  // Every step's pixels in chunks, the chunks of all steps shared out together.
  const int64_t pixels = static_cast<int64_t>(projector_.height()) * projector_.width();
  constexpr int64_t kChunk = 1024 * kBlock;
  const int64_t chunks_per_step = (pixels + kChunk - 1) / kChunk;
  internal::ParallelFor(future_ * chunks_per_step, 0, 1, [&](int64_t begin, int64_t end, int) {
    BlockSelector selector(selector_);
    uint8_t choices[kBlock];
    for (int64_t chunk = begin; chunk < end; ++chunk) {
      const int k = static_cast<int>(chunk / chunks_per_step);
      const StepFeatures& features = *steps[k];
      const StepCandidates& s = candidates.steps[k];
      const int64_t chunk_first = (chunk % chunks_per_step) * kChunk;
      for (int64_t first = chunk_first; first < std::min(pixels, chunk_first + kChunk);
           first += kBlock) {
        if (!features.AnyCandidate(first)) continue;
        features.Block(first, selector.features());
        selector.Choose(choices);
        for (int64_t i = first; i < std::min(pixels, first + kBlock); ++i) {
          const float r = ChosenRange(candidates, s, i, choices[i - first]);
          out.ranges[k][i] = r;
          out.mask_prob[k][i] = r > 0 ? 1.0f : 0.0f;
        }
      }
    }
  });
  return out;
}

}  // namespace lidarcast
