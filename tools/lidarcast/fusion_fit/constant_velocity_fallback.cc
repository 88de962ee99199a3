#include "lidarcast/fusion_fit/constant_velocity_fallback.h"

#include "absl/strings/str_format.h"
#include "lidarcast/fusion_fit/lodo_summary.h"
#include "lidarcast/model/fusion_selector.h"

namespace lidarcast {

std::string WhereConstantVelocityWins(const LodoResults& lodo) {
  std::string worse;
  for (bool posed : {true, false}) {
    if (lodo.pooled[posed ? 1 : 0].empty()) continue;
    const DriveSummary all = Summarize("all", posed, lodo.pooled[posed ? 1 : 0]);
    if (all.mean[0] > all.mean[1]) {
      absl::StrAppendFormat(&worse, "%s%.3f against %.3f %s", worse.empty() ? "" : ", ",
                            all.mean[0], all.mean[1], posed ? "with poses" : "by ICP");
    }
  }
  return worse;
}

std::string FallBackWhereConstantVelocityWins(const LodoResults& lodo, TrainingSettings* served,
                                              nlohmann::json* report) {
  const std::string worse = WhereConstantVelocityWins(lodo);
  (*report)["fallback_to_constant_velocity"] = !worse.empty();
  if (worse.empty()) return "";
  served->cv_below = kMaxConstantVelocityBelowM;
  return absl::StrFormat(
      "\n**The model written answers with constant velocity alone** (every window slower than "
      "%.0f m a frame): leave-one-drive-out the selector is behind it over all windows (%s). "
      "`--fallback=false` writes the selector as trained.\n",
      kMaxConstantVelocityBelowM, worse);
}

}  // namespace lidarcast
