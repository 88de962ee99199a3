// What reduced precision costs in accuracy: the Chamfer distance per step of one model's
// predictions at several precisions against the true future, on the same windows.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/train/window_dataset.h"

namespace lidarcast {

struct PrecisionComparison {
  std::vector<std::string> precisions;       // as resolved ("auto" becomes fp32 or bf16)
  std::vector<std::vector<double>> chamfer;  // [precision][step]: mean over the windows, m^2
  std::vector<int64_t> windows_per_step;     // steps where any prediction was empty are skipped
  int64_t windows = 0;
};

// Evaluates `windows` windows spread evenly over data (loaded with the model's sensor, frames and
// prior). progress(k) after the k-th window.
absl::StatusOr<PrecisionComparison> ComparePrecisions(
    const std::filesystem::path& model_path, const WindowDataset& data,
    const std::vector<std::string>& precisions, int64_t windows, const std::string& device = "cpu",
    const std::function<void(int64_t)>& progress = {});

}  // namespace lidarcast
