// What the server serves: something that turns the last P range images of a sensor (and, when
// known, their poses) into F predicted range images with per-pixel mask probabilities.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/geometry/pose.h"

namespace lidarcast {

struct PredictorInput {
  std::vector<std::vector<float>> past_ranges;  // P images of H * W, oldest first, -1 invalid
  std::vector<Pose> past_poses;                 // empty, or P world poses of the sensor
};

// Where a window's prediction spent its time, for the stages a predictor has (0: none).
struct PredictionStages {
  double candidates_seconds = 0;  // the baselines' points rendered into the future views
  double choice_seconds = 0;      // the features and the selector's choice among them
};

struct PredictorOutput {
  std::vector<std::vector<float>> ranges;     // F images of H * W, -1 where nothing is predicted
  std::vector<std::vector<float>> mask_prob;  // F images of H * W in [0, 1]
  PredictionStages stages;
};

class Predictor {
 public:
  virtual ~Predictor() = default;
  virtual std::string name() const = 0;
  virtual absl::StatusOr<PredictorOutput> Predict(const PredictorInput& input) const = 0;
};

}  // namespace lidarcast
