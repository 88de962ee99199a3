// The learned part of a fusion model (PriorKind::kFusion): a small per-pixel network that, for
// every pixel of every predicted frame, chooses among the baselines' candidates (constant
// velocity, ray tracing, the newest scan as it is) or leaves the pixel empty. Plain data: it
// travels in the model file's metadata as JSON and is evaluated without LibTorch.
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace lidarcast {

// What a pixel can take, in the order of the selector's outputs.
enum FusionChoice {
  kChooseConstantVelocity = 0,
  kChooseRayTracing = 1,
  kChooseNewest = 2,
  kChooseNothing = 3
};
inline constexpr int kFusionChoices = 4;
// Per-pixel features (fusion_features.h lists them).
inline constexpr int kFusionFeatures = 20;

struct DenseLayer {
  int inputs = 0;
  int outputs = 0;
  std::vector<float> weight;  // outputs x inputs, row-major
  std::vector<float> bias;    // outputs
};

inline constexpr int kMaxConstantVelocitySteps = 64;
inline constexpr float kMaxConstantVelocityBelowM = 10.0f;
inline constexpr float kMaxNewestWithinM = 100.0f;

struct FusionSelector {
  std::vector<float> mean;  // feature standardisation, kFusionFeatures each
  std::vector<float> std;
  std::vector<DenseLayer> layers;  // ReLU between layers; the last gives kFusionChoices logits
  // The squared distance (m^2) training charged for an empty pixel: a pixel is filled only where
  // the chosen candidate is expected to lie closer than this to the truth.
  float empty_cost_m2 = 1.0f;
  // The first this many predicted frames keep every constant-velocity point as it is; the
  // selector chooses only for the pixels without one (a few frames ahead, constant velocity's
  // points are hardly off, and leave-one-drive-out measured the rule better than the selector's
  // choice there: docs/TRAINING.md). 0: the selector chooses everywhere.
  int constant_velocity_steps = 0;
  // A window whose newest frame-to-frame motion is shorter than this (metres; 0.3 is 3 m/s at
  // 10 Hz) is answered with constant velocity's points alone, in every frame and with nothing
  // filled: standing or creeping, a pixel the newest scan leaves empty is mostly a true
  // no-return, and what the older scans saw there is stale (docs/TRAINING.md). 0: never.
  float constant_velocity_below_m = 0.0f;
  // The newest scan's point is a candidate only where the window's motion would move it by at
  // most this much (metres) by the predicted frame (a static point, taken where it is): in a
  // turn or at speed the unmoved point lies far from where the sensor will see it, a choice the
  // training drives may never have shown (docs/TRAINING.md). 0: wherever it has a point.
  float newest_within_m = 0.0f;

  absl::Status Validate() const;
  int64_t ParameterCount() const;
};

std::string FusionSelectorToJson(const FusionSelector& selector);
absl::StatusOr<FusionSelector> FusionSelectorFromJson(absl::string_view json_text);

}  // namespace lidarcast
