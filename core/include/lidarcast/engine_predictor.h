// The network as a Predictor: windows of range images in, F predicted range images and mask
// probabilities out, through an Engine. PredictBatch runs several windows in one forward pass
// (the server's batcher); the batch dimension is the only thing it adds.
#pragma once

#include "absl/types/span.h"
#include "lidarcast/engine.h"
#include "lidarcast/predictor.h"

namespace lidarcast {

class EnginePredictor : public Predictor {
 public:
  explicit EnginePredictor(const Engine* engine, PredictOptions options = {});
  std::string name() const override { return "tcnet"; }
  absl::StatusOr<PredictorOutput> Predict(const PredictorInput& input) const override;
  absl::StatusOr<std::vector<PredictorOutput>> PredictBatch(
      absl::Span<const PredictorInput* const> inputs) const;

 private:
  const Engine* engine_;
  PredictOptions options_;
};

}  // namespace lidarcast
