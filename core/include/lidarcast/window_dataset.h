// Training and evaluation samples from KITTI-layout sequences: P past and F future range images,
// one frame apart, projected once and kept in memory.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/sensor_config.h"

namespace lidarcast {

struct WindowSample {
  torch::Tensor past;    // (P, H, W), -1 at invalid pixels
  torch::Tensor future;  // (F, H, W)
};

class WindowDataset {
 public:
  // Projects every scan of the listed sequences (dataset_root/sequences/NN) with `sensor`;
  // progress(done, total) is called while it does.
  static absl::StatusOr<WindowDataset> Load(const std::filesystem::path& dataset_root,
                                            const std::vector<std::string>& sequences,
                                            const SensorConfig& sensor, int past, int future,
                                            const std::function<void(int, int)>& progress = {});

  int64_t size() const { return static_cast<int64_t>(index_.size()); }
  WindowSample Get(int64_t i) const;
  // Stacked samples: past (B, P, H, W), future (B, F, H, W).
  std::pair<torch::Tensor, torch::Tensor> Batch(const std::vector<int64_t>& indices) const;

 private:
  int past_ = 0;
  int future_ = 0;
  std::vector<torch::Tensor> frames_;           // per sequence: (N, H, W) float16
  std::vector<std::pair<int, int64_t>> index_;  // (sequence, first frame of the window)
};

}  // namespace lidarcast
