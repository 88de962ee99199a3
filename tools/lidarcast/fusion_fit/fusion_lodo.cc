#include "lidarcast/fusion_fit/fusion_lodo.h"

#include <algorithm>
#include <cstddef>

#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/progress_bar.h"
#include "lidarcast/fusion_fit/fusion_window.h"

namespace lidarcast {
namespace {

int WindowsToMeasure(const std::vector<FusionDrive>& drives, int lodo_windows) {
  int total = 0;
  for (const FusionDrive& d : drives) {
    int n = static_cast<int>(d.ranges.size()) - kFusionPastFrames - kFusionFutureFrames + 1;
    if (lodo_windows > 0) n = std::min(n, lodo_windows);
    total += d.poses.empty() ? n : 2 * n;
  }
  return total;
}

// A held-out drive's windows, by one motion source.
void AddWindows(const std::string& drive, bool posed, const std::vector<FusionWindowResult>& r,
                LodoResults* results) {
  for (const FusionWindowResult& w : r) {
    nlohmann::json row = {{"drive", drive},
                          {"first_frame", w.first_frame},
                          {"with_poses", posed},
                          {"regime", w.regime.Labels()},
                          {"speed_mps", w.regime.speed_mps}};
    for (int m = 0; m < kFusionMethods; ++m) row[FusionMethodName(m)] = w.chamfer[m];
    results->windows.push_back(row);
  }
  results->rows.push_back(Summarize(drive, posed, r));
  std::vector<FusionWindowResult>& pooled = results->pooled[posed ? 1 : 0];
  pooled.insert(pooled.end(), r.begin(), r.end());
}

}  // namespace

absl::StatusOr<LodoResults> MeasureLeaveOneDriveOut(const LoadedDrives& loaded,
                                                    const RangeProjector& projector,
                                                    const TrainingSettings& settings,
                                                    int lodo_windows) {
  const std::vector<FusionDrive>& drives = loaded.drives;
  LodoResults results;
  tools::ProgressBar bar("leave-one-drive-out", WindowsToMeasure(drives, lodo_windows));
  int done = 0;
  for (size_t held = 0; held < drives.size(); ++held) {
    std::vector<const FusionExamples*> train;
    for (size_t i = 0; i < drives.size(); ++i) {
      if (i != held) train.push_back(&loaded.examples[i]);
    }
    LIDARCAST_ASSIGN_OR_RETURN(FusionSelector selector,
                               TrainFusionSelector(train, settings.selector));
    ApplySelectorRules(settings, &selector);
    for (bool posed : {true, false}) {
      if (posed && drives[held].poses.empty()) continue;
      LIDARCAST_ASSIGN_OR_RETURN(
          const std::vector<FusionWindowResult> r,
          EvaluateFusion(drives[held], projector, selector, posed, kFusionPastFrames,
                         kFusionFutureFrames, lodo_windows,
                         [&] { bar.Update(++done, drives[held].name); }));
      AddWindows(drives[held].name, posed, r, &results);
    }
  }
  bar.Finish();
  return results;
}

}  // namespace lidarcast
