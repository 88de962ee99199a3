// The mean Chamfer distances of a set of measured windows, per method and predicted frame.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "lidarcast/fusion_fit/fusion_window.h"
#include "lidarcast/train/fusion_training.h"

namespace lidarcast {

// The mean over the finite values (a method that predicted nothing has no distance); 0 when none.
double FiniteMean(const std::vector<double>& values);

// Per drive (or regime, or all windows) and motion source: the mean Chamfer distance per method
// (FusionMethodName) and step over its windows, and per method over all their steps.
struct DriveSummary {
  std::string drive;
  bool with_poses = false;
  int windows = 0;
  std::array<std::array<double, kFusionFutureFrames>, kFusionMethods> step_mean{};
  std::array<double, kFusionMethods> mean{};
};

// Each window's chamfer[m] holds kFusionFutureFrames steps.
DriveSummary Summarize(const std::string& drive, bool posed,
                       const std::vector<FusionWindowResult>& windows);

}  // namespace lidarcast
