#include "lidarcast/predict/fused_predictor.h"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <limits>
#include <optional>

#include "lidarcast/base/parallel_for.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/base/target_clones.h"

namespace lidarcast {
namespace {

#define LIDARCAST_SELECTOR_CLONES \
  LIDARCAST_TARGET_CLONES("arch=x86-64-v4", "arch=x86-64-v3", "default")

// The selector runs on blocks of kBlock pixels, one pixel per lane: a block's features are
// stored feature-major (x[k] holds feature k of every pixel), so each weight is broadcast once
// per block and the sums of kBlock pixels advance together: 16 lanes fill an AVX-512 register
// (the features are computed 8 pixels at a time, and the pixels that need a choice gathered).
constexpr int kBlock = 2 * kFeatureBlock;
typedef float Lanes __attribute__((vector_size(kBlock * sizeof(float))));

// Outputs [first, first + J) of a layer (weight row-major, outputs x inputs) for kPair blocks;
// the J x kPair sums stay in registers and each weight is loaded once for all of them (one load
// per multiply-add would leave the FMA units waiting on the load ports). Each pixel is summed in
// input order from the bias, as a scalar loop would.
constexpr int kPair = 2;
template <int J>
__attribute__((always_inline)) inline void DenseOutputs(const DenseLayer& layer, int first,
                                                        bool relu, const Lanes* const* x,
                                                        Lanes* const* y) {
  Lanes acc[kPair][J];
  for (int b = 0; b < kPair; ++b) {
    for (int j = 0; j < J; ++j) acc[b][j] = Lanes{} + layer.bias[first + j];
  }
  const float* w = layer.weight.data() + static_cast<size_t>(first) * layer.inputs;
  for (int i = 0; i < layer.inputs; ++i) {
    Lanes xi[kPair];
    for (int b = 0; b < kPair; ++b) xi[b] = x[b][i];
    for (int j = 0; j < J; ++j) {
      const float wj = w[j * layer.inputs + i];
      for (int b = 0; b < kPair; ++b) acc[b][j] += wj * xi[b];
    }
  }
  const Lanes zero{};
  for (int b = 0; b < kPair; ++b) {
    for (int j = 0; j < J; ++j) {
      y[b][first + j] = relu ? (acc[b][j] > zero ? acc[b][j] : zero) : acc[b][j];
    }
  }
}

__attribute__((always_inline)) inline void DenseBlocks(const DenseLayer& layer, bool relu,
                                                       const Lanes* const* x, Lanes* const* y) {
  int o = 0;
  for (; o + 6 <= layer.outputs; o += 6) DenseOutputs<6>(layer, o, relu, x, y);
  if (o + 4 <= layer.outputs) DenseOutputs<4>(layer, o, relu, x, y), o += 4;
  if (o + 2 <= layer.outputs) DenseOutputs<2>(layer, o, relu, x, y), o += 2;
  if (o < layer.outputs) DenseOutputs<1>(layer, o, relu, x, y);
}

// The choices of kPair blocks: x[b] holds block b's kFusionFeatures raw features
// (feature-major), scratch room for 2 x kPair of the widest layer's outputs. A candidate a pixel
// lacks is never chosen. Cloned for x86-64-v3 (AVX2 with FMA, 8% faster here) and chosen at run
// time; a CPU without it rounds the logits differently in the last bit.
LIDARCAST_SELECTOR_CLONES
void ChooseBlocks(const FusionSelector& selector, const Lanes* inv_std, Lanes* const* x,
                  Lanes* scratch, int widest, uint8_t (*choices)[kBlock]) {
  Lanes* in[kPair];
  Lanes* out[kPair];
  for (int b = 0; b < kPair; ++b) {
    in[b] = scratch + 2 * b * widest;
    out[b] = in[b] + widest;
    for (int k = 0; k < kFusionFeatures; ++k) {
      in[b][k] = (x[b][k] - selector.mean[k]) * inv_std[k];
    }
  }
  for (size_t l = 0; l < selector.layers.size(); ++l) {
    DenseBlocks(selector.layers[l], l + 1 < selector.layers.size(), in, out);
    for (int b = 0; b < kPair; ++b) std::swap(in[b], out[b]);
  }
  for (int b = 0; b < kPair; ++b) {
    for (int p = 0; p < kBlock; ++p) {
      int best = kChooseNothing;
      float best_logit = in[b][kChooseNothing][p];
      for (int c = 0; c < kChooseNothing; ++c) {
        if (x[b][c][p] > 0 && in[b][c][p] > best_logit) best_logit = in[b][c][p], best = c;
      }
      choices[b][p] = static_cast<uint8_t>(best);
    }
  }
}

// The selector's weights and scratch room for one thread. Blocks are chosen kPair at a time:
// a block's raw features go in features(slot) (feature-major), Choose() gives the choices of
// slots [0, kPair); a slot not filled since the last Choose() is computed and ignored.
class BlockSelector {
 public:
  explicit BlockSelector(const FusionSelector& selector) : selector_(selector) {
    for (const DenseLayer& l : selector.layers) widest_ = std::max(widest_, l.outputs);
    const size_t lanes = kPair * (kFusionFeatures + 2 * static_cast<size_t>(widest_));
    // Aligned by hand (a std::vector<Lanes> would drop the vector type's alignment).
    storage_.assign((lanes + 1) * kBlock, 0.0f);
    const auto address = reinterpret_cast<uintptr_t>(storage_.data());
    const uintptr_t aligned = (address + sizeof(Lanes) - 1) / sizeof(Lanes) * sizeof(Lanes);
    auto* base = reinterpret_cast<Lanes*>(aligned);  // NOLINT(performance-no-int-to-ptr)
    for (int b = 0; b < kPair; ++b) x_[b] = base + b * kFusionFeatures;
    scratch_ = base + kPair * kFusionFeatures;
    for (int k = 0; k < kFusionFeatures; ++k) inv_std_[k] = Lanes{} + 1.0f / selector.std[k];
  }

  float* features(int slot) { return reinterpret_cast<float*>(x_[slot]); }
  void Choose(uint8_t (*choices)[kBlock]) {
    ChooseBlocks(selector_, inv_std_, x_, scratch_, widest_, choices);
  }

 private:
  const FusionSelector& selector_;
  int widest_ = kFusionFeatures;
  Lanes inv_std_[kFusionFeatures];
  Lanes* x_[kPair] = {};
  std::vector<float> storage_;
  Lanes* scratch_ = nullptr;
};

// The range a choice gives pixel i (-1: nothing), without branches; with keep_cv (a step below
// FusionSelector::constant_velocity_steps) a pixel with a constant-velocity point keeps it.
// newest_points: the step's newest-scan candidates (StepCandidates::Newest), looked up once a
// step.
inline float ChosenRange(const std::vector<float>& newest_points, const StepCandidates& s, size_t i,
                         uint8_t choice, bool keep_cv) {
  const float cv = s.constant_velocity[i];
  const float rt = s.ray_tracing[i];
  const float newest = newest_points[i];
  const float moved = choice == kChooseConstantVelocity ? cv : rt;
  const float any = choice == kChooseNewest ? newest : moved;
  const float chosen = choice >= kChooseNothing ? -1.0f : any;
  return keep_cv && cv > 0 ? cv : chosen;
}

}  // namespace

std::vector<uint8_t> SelectFusionChoices(const FusionSelector& selector,
                                         const std::vector<float>& features) {
  const int64_t pixels = static_cast<int64_t>(features.size()) / kFusionFeatures;
  std::vector<uint8_t> choices(pixels, kChooseNothing);
  internal::ParallelFor(pixels, 0, 16384, [&](int64_t begin, int64_t end, int) {
    BlockSelector blocks(selector);
    int64_t pending[kPair][kBlock];
    int filled[kPair] = {};
    int slot = 0;
    const auto run = [&] {  // the blocks in slots [0, slot)
      uint8_t block_choices[kPair][kBlock];
      blocks.Choose(block_choices);
      for (int b = 0; b < slot; ++b) {
        for (int l = 0; l < filled[b]; ++l) choices[pending[b][l]] = block_choices[b][l];
        filled[b] = 0;
      }
      slot = 0;
    };
    const auto close_block = [&] {
      float* x = blocks.features(slot);
      for (int l = filled[slot]; l < kBlock; ++l) {  // pad with the first pixel
        for (int k = 0; k < kFusionFeatures; ++k) x[k * kBlock + l] = x[k * kBlock];
      }
      if (++slot == kPair) run();
    };
    for (int64_t i = begin; i < end; ++i) {  // pixels with a candidate, gathered in blocks
      const float* f = features.data() + i * kFusionFeatures;
      if (!(f[0] > 0 || f[1] > 0 || f[2] > 0)) continue;
      float* x = blocks.features(slot);
      for (int k = 0; k < kFusionFeatures; ++k) x[k * kBlock + filled[slot]] = f[k];
      pending[slot][filled[slot]] = i;
      if (++filled[slot] == kBlock) close_block();
    }
    if (filled[slot] > 0) close_block();
    if (slot > 0) run();
  });
  return choices;
}

std::vector<float> ApplyFusionChoices(const WindowCandidates& c, int step,
                                      const std::vector<uint8_t>& choices,
                                      int constant_velocity_steps) {
  const StepCandidates& s = c.steps[step];
  const bool keep = step < constant_velocity_steps;
  std::vector<float> out(choices.size(), -1.0f);
  const std::vector<float>& newest = s.Newest(*c.newest);
  for (size_t i = 0; i < choices.size(); ++i) out[i] = ChosenRange(newest, s, i, choices[i], keep);
  return out;
}

bool AnswersConstantVelocity(const FusionSelector& selector, const WindowCandidates& c) {
  return c.motion.translation().norm() < selector.constant_velocity_below_m;
}

std::vector<float> FusedRanges(const FusionSelector& selector, const WindowCandidates& c, int step,
                               const std::vector<uint8_t>& choices) {
  if (AnswersConstantVelocity(selector, c)) return c.steps[step].constant_velocity;
  return ApplyFusionChoices(c, step, choices, selector.constant_velocity_steps);
}

FusedPredictor::FusedPredictor(FusionSelector selector, const RangeProjector& projector,
                               int future_frames, IcpOptions icp)
    : selector_(std::move(selector)), projector_(projector), future_(future_frames), icp_(icp) {}

absl::StatusOr<PredictorOutput> FusedPredictor::Predict(const PredictorInput& input) const {
  const auto start = std::chrono::steady_clock::now();
  LIDARCAST_ASSIGN_OR_RETURN(WindowCandidates candidates,
                             RenderFusionCandidates(input, projector_, future_, icp_));
  KeepNewestWithin(selector_.newest_within_m, projector_, &candidates);
  const auto rendered = std::chrono::steady_clock::now();
  PredictorOutput out = Choose(candidates);
  out.stages.candidates_seconds = std::chrono::duration<double>(rendered - start).count();
  out.stages.choice_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - rendered).count();
  return out;
}

PredictorOutput FusedPredictor::Choose(const WindowCandidates& rendered) const {
  // Candidates rendered for another predictor (the evaluation's baselines) keep every newest point.
  std::optional<WindowCandidates> kept;
  if (selector_.newest_within_m > 0 && !rendered.steps.empty() &&
      rendered.steps[0].newest_kept.empty()) {
    kept.emplace(rendered);
    KeepNewestWithin(selector_.newest_within_m, projector_, &*kept);
  }
  const WindowCandidates& candidates = kept ? *kept : rendered;
  PredictorOutput out;
  out.ranges.resize(future_);
  out.mask_prob.resize(future_);
  if (AnswersConstantVelocity(selector_, candidates)) {
    for (int k = 0; k < future_; ++k) {
      out.ranges[k] = candidates.steps[k].constant_velocity;
      out.mask_prob[k].resize(out.ranges[k].size());
      for (size_t i = 0; i < out.ranges[k].size(); ++i)
        out.mask_prob[k][i] = out.ranges[k][i] > 0 ? 1.0f : 0.0f;
    }
    return out;
  }
  std::vector<std::optional<StepFeatures>> steps(future_);
  internal::ParallelFor(future_, future_, 1, [&](int64_t begin, int64_t end, int) {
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
  // A block per chunk, handed out as threads free up.
  const int64_t chunks = future_ * chunks_per_step;
  internal::ParallelFor(chunks, static_cast<int>(chunks), 1, [&](int64_t begin, int64_t end, int) {
    BlockSelector selector(selector_);
    // The pixels that need the selector, gathered a lane each into kPair blocks: `slot` blocks
    // full, `lanes` lanes of the next.
    int64_t pending[kPair][kBlock];
    int slot = 0, lanes = 0;
    float block[kFusionFeatures * kFeatureBlock];
    const auto run = [&](int k) {
      const int used = slot + (lanes > 0 ? 1 : 0);
      if (used == 0) return;
      if (lanes > 0) {  // pad with the block's first pixel
        float* x = selector.features(slot);
        for (int l = lanes; l < kBlock; ++l) {
          for (int f = 0; f < kFusionFeatures; ++f) x[f * kBlock + l] = x[f * kBlock];
        }
      }
      uint8_t choices[kPair][kBlock];
      selector.Choose(choices);
      const StepCandidates& s = candidates.steps[k];
      const std::vector<float>& newest = s.Newest(*candidates.newest);
      const bool keep = k < selector_.constant_velocity_steps;
      for (int b = 0; b < used; ++b) {
        const int n = b < slot ? kBlock : lanes;
        for (int l = 0; l < n; ++l) {
          const int64_t i = pending[b][l];
          const float r = ChosenRange(newest, s, i, choices[b][l], keep);
          out.ranges[k][i] = r;
          out.mask_prob[k][i] = r > 0 ? 1.0f : 0.0f;
        }
      }
      slot = lanes = 0;
    };
    for (int64_t chunk = begin; chunk < end; ++chunk) {
      const int k = static_cast<int>(chunk / chunks_per_step);
      const StepFeatures& features = *steps[k];
      // Below constant_velocity_steps a pixel with a constant-velocity point keeps it: only the
      // others need the selector.
      const bool keep = k < selector_.constant_velocity_steps;
      const std::vector<float>& cv = candidates.steps[k].constant_velocity;
      const int64_t chunk_first = (chunk % chunks_per_step) * kChunk;
      const int64_t chunk_last = std::min(pixels, chunk_first + kChunk);
      for (int64_t first = chunk_first; first < chunk_last; first += kFeatureBlock) {
        int needed[kFeatureBlock];
        int n = 0;
        for (int64_t i = first; i < std::min(chunk_last, first + kFeatureBlock); ++i) {
          if (!features.HasCandidate(i)) continue;
          if (keep && cv[i] > 0) {
            out.ranges[k][i] = cv[i];
            out.mask_prob[k][i] = 1.0f;
            continue;
          }
          needed[n++] = static_cast<int>(i - first);
        }
        if (n == 0) continue;
        features.Block(first, block);
        if (n == kFeatureBlock && lanes % kFeatureBlock == 0) {  // the whole block, lanes at once
          float* x = selector.features(slot);
          for (int f = 0; f < kFusionFeatures; ++f) {
            std::copy_n(block + f * kFeatureBlock, kFeatureBlock, x + f * kBlock + lanes);
          }
          for (int l = 0; l < kFeatureBlock; ++l) pending[slot][lanes + l] = first + l;
          lanes += kFeatureBlock;
          if (lanes == kBlock) {
            lanes = 0;
            if (++slot == kPair) run(k);
          }
          continue;
        }
        for (int j = 0; j < n; ++j) {
          float* x = selector.features(slot);
          for (int f = 0; f < kFusionFeatures; ++f) {
            x[f * kBlock + lanes] = block[f * kFeatureBlock + needed[j]];
          }
          pending[slot][lanes] = first + needed[j];
          if (++lanes == kBlock) {
            lanes = 0;
            if (++slot == kPair) run(k);
          }
        }
      }
      run(k);
    }
  });
  return out;
}

}  // namespace lidarcast
