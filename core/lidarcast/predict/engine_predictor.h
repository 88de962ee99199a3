// The network as a Predictor: windows of range images in, F predicted range images and mask
// probabilities out, through an Engine. PredictBatch runs several windows in one forward pass
// (the server's batcher); the batch dimension is the only thing it adds.
#pragma once

#include <torch/types.h>

#include <memory>
#include <vector>

#include "absl/types/span.h"
#include "lidarcast/predict/engine.h"
#include "lidarcast/predict/predictor.h"

namespace lidarcast {

// The baseline a model with a prior refines (NetworkConfig::prior), for its sensor; nullptr for
// models without one.
absl::StatusOr<std::unique_ptr<Predictor>> MakePriorPredictor(const ModelMetadata& metadata);

// The prior of one window; where scan registration fails (too few points, no structure) and the
// window has no poses, the sensor is assumed to stand still rather than the window failing.
absl::StatusOr<PredictorOutput> PredictPrior(const Predictor& prior, const PredictorInput& input);

// Windows' range images stacked into one (B, N, H, W) float32 tensor.
torch::Tensor StackRangeImages(const std::vector<const std::vector<std::vector<float>>*>& images,
                               int height, int width);

class EnginePredictor : public Predictor {
 public:
  // For a model with a prior, the prior is computed here for each window (in parallel over the
  // batch) and handed to the engine with the window.
  explicit EnginePredictor(const Engine* engine, PredictOptions options = {});
  std::string name() const override { return "tcnet"; }
  absl::StatusOr<PredictorOutput> Predict(const PredictorInput& input) const override;
  absl::StatusOr<std::vector<PredictorOutput>> PredictBatch(
      absl::Span<const PredictorInput* const> inputs) const;

 private:
  const Engine* engine_;
  PredictOptions options_;
  absl::StatusOr<std::unique_ptr<Predictor>> prior_;
};

}  // namespace lidarcast
