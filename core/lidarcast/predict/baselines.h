// The paper's three baselines, as Predictors: identity (the last scan, repeated), constant
// velocity (the last scan moved by the last motion, per step) and ray tracing (all P past scans
// moved into each predicted pose and rendered into one denser range image, closest wins). The
// motion comes from the poses when the input has them, otherwise from ICP between the last two
// scans.
#pragma once

#include <memory>

#include "lidarcast/geometry/ego_motion.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/predict/predictor.h"

namespace lidarcast {

enum class BaselineKind { kIdentity, kConstantVelocity, kRayTracing };

const char* BaselineName(BaselineKind kind);

class BaselinePredictor : public Predictor {
 public:
  BaselinePredictor(BaselineKind kind, const RangeProjector& projector, int future_frames,
                    IcpOptions icp = {});
  std::string name() const override { return BaselineName(kind_); }
  absl::StatusOr<PredictorOutput> Predict(const PredictorInput& input) const override;

 private:
  BaselineKind kind_;
  RangeProjector projector_;
  int future_;
  IcpOptions icp_;
};

}  // namespace lidarcast
