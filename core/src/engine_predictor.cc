#include "lidarcast/engine_predictor.h"

#include <torch/torch.h>

#include <cstring>

#include "absl/strings/str_cat.h"
#include "lidarcast/status_macros.h"

namespace lidarcast {

EnginePredictor::EnginePredictor(const Engine* engine, PredictOptions options)
    : engine_(engine), options_(options) {
  options_.reproject = false;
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
  torch::Tensor x = torch::empty({batch, past, net.height, net.width});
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
      std::memcpy(x[b][p].data_ptr<float>(), ranges[p].data(), pixels * sizeof(float));
    }
  }
  LIDARCAST_ASSIGN_OR_RETURN(EnginePrediction y, engine_->Predict(x, options_));
  const torch::Tensor range = y.range.to(torch::kCPU, torch::kFloat).contiguous();
  const torch::Tensor mask = y.mask_prob.to(torch::kCPU, torch::kFloat).contiguous();
  const int64_t frames = range.size(1);
  std::vector<PredictorOutput> out(batch);
  for (int64_t b = 0; b < batch; ++b) {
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
