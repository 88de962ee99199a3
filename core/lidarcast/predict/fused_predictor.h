// The prior of a fusion model (PriorKind::kFusion) as a Predictor: every pixel of every predicted
// frame takes what the learned selector (fusion_selector.h) chooses among the constant-velocity
// point, the ray-tracing point and the newest scan's point, or stays empty.
#pragma once

#include <string>
#include <vector>

#include "lidarcast/geometry/ego_motion.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/model/fusion_selector.h"
#include "lidarcast/predict/fusion_candidates.h"
#include "lidarcast/predict/predictor.h"

namespace lidarcast {

// The selector's choice for each pixel (FusionChoice); candidates a pixel lacks are never chosen,
// pixels without any stay kChooseNothing. features: (pixels x kFusionFeatures), as FusionFeatures.
std::vector<uint8_t> SelectFusionChoices(const FusionSelector& selector,
                                         const std::vector<float>& features);

// The ranges the choices give for step `step`; a step below constant_velocity_steps keeps every
// constant-velocity point (FusionSelector::constant_velocity_steps), whatever the choice.
std::vector<float> ApplyFusionChoices(const WindowCandidates& candidates, int step,
                                      const std::vector<uint8_t>& choices,
                                      int constant_velocity_steps = 0);

// Whether the selector answers this window with constant velocity's points alone
// (FusionSelector::constant_velocity_below_m).
bool AnswersConstantVelocity(const FusionSelector& selector, const WindowCandidates& candidates);

// What the served path answers for step `step`: constant velocity's image where
// AnswersConstantVelocity, else ApplyFusionChoices with the selector's constant_velocity_steps.
std::vector<float> FusedRanges(const FusionSelector& selector, const WindowCandidates& candidates,
                               int step, const std::vector<uint8_t>& choices);

class FusedPredictor : public Predictor {
 public:
  // selector must be valid (FusionSelector::Validate).
  FusedPredictor(FusionSelector selector, const RangeProjector& projector, int future_frames,
                 IcpOptions icp = {});
  std::string name() const override { return "fusion"; }
  absl::StatusOr<PredictorOutput> Predict(const PredictorInput& input) const override;
  // The same for candidates already rendered (at this predictor's sensor and horizon; the
  // selector's newest_within_m is applied here where they keep every newest point).
  PredictorOutput Choose(const WindowCandidates& rendered) const;

 private:
  FusionSelector selector_;
  RangeProjector projector_;
  int future_;
  IcpOptions icp_;
};

}  // namespace lidarcast
