#include "lidarcast/predict/engine_predictor.h"

#include <torch/torch.h>

#include <cstring>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/parallel_for.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/network/constant_prior_outputs.h"
#include "lidarcast/predict/baselines.h"
#include "lidarcast/predict/fused_predictor.h"

namespace lidarcast {

absl::StatusOr<std::unique_ptr<Predictor>> MakePriorPredictor(const ModelMetadata& metadata) {
  const NetworkConfig& net = metadata.network;
  if (net.prior == PriorKind::kNone) return std::unique_ptr<Predictor>();
  LIDARCAST_ASSIGN_OR_RETURN(RangeProjector projector, RangeProjector::Create(metadata.sensor));
  if (net.prior == PriorKind::kFusion) {
    if (!metadata.fusion) return absl::InvalidArgumentError("a fusion model needs its selector");
    LIDARCAST_RETURN_IF_ERROR(metadata.fusion->Validate());
    return std::unique_ptr<Predictor>(
        std::make_unique<FusedPredictor>(*metadata.fusion, projector, net.future_frames()));
  }
  return std::unique_ptr<Predictor>(std::make_unique<BaselinePredictor>(
      BaselineKind::kRayTracing, projector, net.future_frames()));
}

torch::Tensor StackRangeImages(const std::vector<const std::vector<std::vector<float>>*>& images,
                               int height, int width) {
  const int64_t pixels = static_cast<int64_t>(height) * width;
  const int64_t frames = images.empty() ? 0 : static_cast<int64_t>(images[0]->size());
  torch::Tensor x = torch::empty({static_cast<int64_t>(images.size()), frames, height, width});
  for (size_t b = 0; b < images.size(); ++b) {
    for (int64_t f = 0; f < frames; ++f) {
      std::memcpy(x[b][f].data_ptr<float>(), (*images[b])[f].data(), pixels * sizeof(float));
    }
  }
  return x;
}

EnginePredictor::EnginePredictor(const Engine* engine, PredictOptions options)
    : engine_(engine), options_(options), prior_(MakePriorPredictor(engine->metadata())) {
  options_.reproject = false;
}

absl::StatusOr<PredictorOutput> PredictPrior(const Predictor& prior, const PredictorInput& input) {
  absl::StatusOr<PredictorOutput> out = prior.Predict(input);
  if (out.ok() || !input.past_poses.empty()) return out;
  PredictorInput still = input;
  still.past_poses.assign(input.past_ranges.size(), Pose::Identity());
  return prior.Predict(still);
}

absl::StatusOr<PredictorOutput> EnginePredictor::Predict(const PredictorInput& input) const {
  const PredictorInput* one = &input;
  LIDARCAST_ASSIGN_OR_RETURN(std::vector<PredictorOutput> out, PredictBatch({&one, 1}));
  return std::move(out[0]);
}

absl::StatusOr<std::vector<PredictorOutput>> EnginePredictor::PredictBatch(
    absl::Span<const PredictorInput* const> inputs) const {
  const NetworkConfig& net = engine_->metadata().network;
  const int past = net.past_frames;
  const int64_t pixels = static_cast<int64_t>(net.height) * net.width;
  const int64_t batch = static_cast<int64_t>(inputs.size());
  if (batch == 0) return std::vector<PredictorOutput>{};
  if (!prior_.ok()) return prior_.status();
  std::vector<const std::vector<std::vector<float>>*> windows;
  for (int64_t b = 0; b < batch; ++b) {
    const auto& ranges = inputs[b]->past_ranges;
    if (static_cast<int>(ranges.size()) != past) {
      return absl::InvalidArgumentError(
          absl::StrCat("a window holds ", past, " range images, not ", ranges.size()));
    }
    for (int p = 0; p < past; ++p) {
      if (static_cast<int64_t>(ranges[p].size()) != pixels) {
        return absl::InvalidArgumentError(
            absl::StrCat("range image ", p, " has ", ranges[p].size(), " pixels, not ", pixels));
      }
    }
    windows.push_back(&ranges);
  }
  std::vector<absl::StatusOr<PredictorOutput>> priors;
  if (*prior_ != nullptr) {
    priors.assign(batch, absl::UnknownError("not run"));
    internal::ParallelFor(batch, static_cast<int>(batch), 1, [&](int64_t begin, int64_t end, int) {
      for (int64_t b = begin; b < end; ++b) priors[b] = PredictPrior(**prior_, *inputs[b]);
    });
    for (const auto& p : priors) {
      if (!p.ok()) return p.status();
    }
  }
  const ConstantPriorOutputs* constant = engine_->constant_prior_outputs();
  if (constant != nullptr && *prior_ != nullptr &&
      (options_.horizon == 0 || options_.horizon == constant->frames())) {
    // The network's output does not depend on the window: each prior is mapped as the engine
    // would, without tensors.
    // Mapped in place, in the prior's own images (no new 5 MB per window to fill).
    std::vector<PredictorOutput> out(batch);
    for (int64_t b = 0; b < batch; ++b) {
      const float* newest = inputs[b]->past_ranges.back().data();
      PredictorOutput& prior = *priors[b];
      prior.ranges.resize(constant->frames());
      prior.mask_prob.resize(constant->frames());
      for (int f = 0; f < constant->frames(); ++f) {
        prior.ranges[f].resize(pixels, -1.0f);
        prior.mask_prob[f].resize(pixels);
        constant->Map(f, prior.ranges[f].data(), newest, prior.ranges[f].data(),
                      prior.mask_prob[f].data());
      }
      out[b] = std::move(prior);
    }
    return out;
  }
  const torch::Tensor x = StackRangeImages(windows, net.height, net.width);
  torch::Tensor prior;
  if (*prior_ != nullptr) {
    std::vector<const std::vector<std::vector<float>>*> prior_ranges;
    prior_ranges.reserve(priors.size());
    for (const auto& p : priors) prior_ranges.push_back(&p->ranges);
    prior = StackRangeImages(prior_ranges, net.height, net.width);
  }
  LIDARCAST_ASSIGN_OR_RETURN(EnginePrediction y, engine_->Predict(x, options_, prior));
  const torch::Tensor range = y.range.to(torch::kCPU, torch::kFloat).contiguous();
  const torch::Tensor mask = y.mask_prob.to(torch::kCPU, torch::kFloat).contiguous();
  const int64_t frames = range.size(1);
  std::vector<PredictorOutput> out(batch);
  for (int64_t b = 0; b < batch; ++b) {
    if (!priors.empty()) out[b].stages = priors[b]->stages;
    for (int64_t f = 0; f < frames; ++f) {
      const float* r = range[b][f].data_ptr<float>();
      const float* m = mask[b][f].data_ptr<float>();
      out[b].ranges.emplace_back(r, r + pixels);
      out[b].mask_prob.emplace_back(m, m + pixels);
    }
  }
  return out;
}

}  // namespace lidarcast
