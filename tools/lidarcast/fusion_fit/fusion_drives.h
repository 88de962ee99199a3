// lidarcast-train-fusion's drives, read once: every scan of each and its training examples.
#pragma once

#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/drive/recorded_drive.h"
#include "lidarcast/fusion_fit/drive_specs.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/train/fusion_training.h"

namespace lidarcast {

// drives[i] and examples[i] are the i-th spec's.
struct LoadedDrives {
  std::vector<FusionDrive> drives;
  std::vector<FusionExamples> examples;
};

// Every drive needs at least one window (kFusionPastFrames + kFusionFutureFrames frames). Shows a
// progress bar on stderr.
absl::StatusOr<LoadedDrives> LoadDrives(const std::vector<DriveSpec>& specs,
                                        const DriveOptions& drive_options,
                                        const RangeProjector& projector,
                                        const FusionExampleOptions& examples);

}  // namespace lidarcast
