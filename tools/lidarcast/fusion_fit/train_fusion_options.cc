#include "lidarcast/fusion_fit/train_fusion_options.h"

#include <cstdint>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/fusion_fit/drive_specs.h"
#include "lidarcast/fusion_fit/fusion_window.h"

namespace lidarcast {

absl::StatusOr<TrainingSettings> TrainingSettingsFrom(const TrainFusionOptions& options) {
  TrainingSettings t;
  FusionExampleOptions& eo = t.examples;
  eo.past_frames = kFusionPastFrames;
  eo.future_frames = kFusionFutureFrames;
  eo.max_windows = options.max_windows;
  eo.pixels_per_step = options.pixels_per_step;
  eo.max_distance_m = static_cast<float>(options.max_distance);
  eo.seed = static_cast<uint64_t>(options.seed);
  eo.empty_cost_m2 = static_cast<float>(options.empty_cost);
  eo.empty_cost_relative = static_cast<float>(options.empty_cost_relative);
  if (eo.pixels_per_step < 1 || eo.max_windows < 1 || !(eo.max_distance_m > 0) ||
      eo.empty_cost_relative < 0 || options.lodo_windows < 0) {
    return absl::InvalidArgumentError(
        "--pixels_per_step, --max_windows and --max_distance must be positive, "
        "--empty_cost_relative and --lodo_windows not negative");
  }
  SelectorTrainingOptions& so = t.selector;
  LIDARCAST_ASSIGN_OR_RETURN(so.hidden, ParseHidden(options.hidden));
  so.iterations = options.iterations;
  so.batch = options.batch;
  so.learning_rate = options.lr;
  so.seed = eo.seed;
  t.cv_steps = options.constant_velocity_steps;
  if (t.cv_steps < 0 || t.cv_steps > kMaxConstantVelocitySteps) {
    return absl::InvalidArgumentError(
        absl::StrCat("--constant_velocity_steps must lie in [0, ", kMaxConstantVelocitySteps, "]"));
  }
  t.cv_below = static_cast<float>(options.constant_velocity_below);
  if (!(t.cv_below >= 0.0f && t.cv_below <= kMaxConstantVelocityBelowM)) {
    return absl::InvalidArgumentError(absl::StrCat("--constant_velocity_below must lie in [0, ",
                                                   kMaxConstantVelocityBelowM, "]"));
  }
  t.newest_within = static_cast<float>(options.newest_within);
  if (!(t.newest_within >= 0.0f && t.newest_within <= kMaxNewestWithinM)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--newest_within must lie in [0, ", kMaxNewestWithinM, "]"));
  }
  eo.newest_within_m = t.newest_within;
  eo.constant_velocity_steps = t.cv_steps;
  eo.constant_velocity_below_m = t.cv_below;
  eo.full_choice_weight = options.full_choice_weight;
  if (eo.full_choice_weight < 1 || eo.full_choice_weight > 64) {
    return absl::InvalidArgumentError("--full_choice_weight must lie in [1, 64]");
  }
  if (so.iterations < 1 || so.batch < 1 || !(so.learning_rate > 0) || !(eo.empty_cost_m2 > 0)) {
    return absl::InvalidArgumentError(
        "--iterations, --batch, --lr and --empty_cost must be positive");
  }
  return t;
}

void ApplySelectorRules(const TrainingSettings& settings, FusionSelector* selector) {
  selector->constant_velocity_steps = settings.cv_steps;
  selector->constant_velocity_below_m = settings.cv_below;
  selector->newest_within_m = settings.newest_within;
}

}  // namespace lidarcast
