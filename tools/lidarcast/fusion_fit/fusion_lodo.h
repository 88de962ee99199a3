// Leave-one-drive-out: each drive's windows measured (fusion against both baselines, with the
// drive's poses where it has them and by ICP) with a selector trained on all the other drives.
#pragma once

#include <nlohmann/json.hpp>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/fusion_fit/fusion_drives.h"
#include "lidarcast/fusion_fit/lodo_summary.h"
#include "lidarcast/fusion_fit/train_fusion_options.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/train/fusion_training.h"

namespace lidarcast {

struct LodoResults {
  // Per held-out drive in order, with poses (where it has them) and then by ICP.
  std::vector<DriveSummary> rows;
  std::vector<FusionWindowResult> pooled[2];  // [with poses]: every drive's windows
  // One object per window: drive, first_frame, with_poses, regime, speed_mps and each method's
  // Chamfer distance per step.
  nlohmann::json windows = nlohmann::json::array();
};

// lodo_windows > 0: at most that many windows per drive. Shows a progress bar on stderr.
absl::StatusOr<LodoResults> MeasureLeaveOneDriveOut(const LoadedDrives& loaded,
                                                    const RangeProjector& projector,
                                                    const TrainingSettings& settings,
                                                    int lodo_windows);

}  // namespace lidarcast
