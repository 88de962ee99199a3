#include "lidarcast/fusion_fit/served_selector.h"

#include <vector>

#include "lidarcast/base/status_macros.h"
#include "lidarcast/train/fusion_training.h"

namespace lidarcast {

absl::StatusOr<ServedSelector> TrainServedSelector(const LoadedDrives& loaded,
                                                   const TrainingSettings& served) {
  ServedSelector out;
  std::vector<const FusionExamples*> all;
  for (const FusionExamples& e : loaded.examples) {
    all.push_back(&e);
    out.training_pixels += e.rows;
  }
  LIDARCAST_ASSIGN_OR_RETURN(out.selector, TrainFusionSelector(all, served.selector));
  out.selector.empty_cost_m2 = served.examples.empty_cost_m2;
  ApplySelectorRules(served, &out.selector);
  return out;
}

}  // namespace lidarcast
