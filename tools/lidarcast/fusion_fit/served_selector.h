// The selector the model file serves: trained on every drive's examples, with the served
// constant-velocity rules.
#pragma once

#include <cstdint>

#include "absl/status/statusor.h"
#include "lidarcast/fusion_fit/fusion_drives.h"
#include "lidarcast/fusion_fit/train_fusion_options.h"
#include "lidarcast/model/fusion_selector.h"

namespace lidarcast {

struct ServedSelector {
  FusionSelector selector;
  int64_t training_pixels = 0;  // the examples' rows over every drive
};

// `served`: the training settings, with the constant-velocity fallback where it applies.
absl::StatusOr<ServedSelector> TrainServedSelector(const LoadedDrives& loaded,
                                                   const TrainingSettings& served);

}  // namespace lidarcast
