// Training and evaluation samples from KITTI-layout sequences: P past and F future range images,
// one frame apart, projected once and kept in memory.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/kitti_sequence.h"
#include "lidarcast/network_config.h"
#include "lidarcast/sensor_config.h"

namespace lidarcast {

struct WindowSample {
  torch::Tensor past;    // (P, H, W), -1 at invalid pixels
  torch::Tensor future;  // (F, H, W)
};

struct WindowBatch {
  torch::Tensor past;    // (B, P, H, W)
  torch::Tensor future;  // (B, F, H, W)
  torch::Tensor prior;   // (B, F, H, W) when the dataset computed priors, else undefined
};

// The batch seen in a mirror (y to -y): every range image's columns reversed.
WindowBatch MirroredBatch(const WindowBatch& batch);

class WindowDataset {
 public:
  // Projects every scan of the listed sequences (dataset_root/sequences/NN) with `sensor`;
  // progress(done, total) is called while it does. With a prior, every window's prior
  // prediction is computed once (from the sequence's poses where it has them) and kept too.
  static absl::StatusOr<WindowDataset> Load(const std::filesystem::path& dataset_root,
                                            const std::vector<std::string>& sequences,
                                            const SensorConfig& sensor, int past, int future,
                                            const std::function<void(int, int)>& progress = {},
                                            PriorKind prior = PriorKind::kNone);

  int64_t size() const { return static_cast<int64_t>(index_.size()); }
  WindowSample Get(int64_t i) const;
  // Stacked samples (and their priors).
  WindowBatch Batch(const std::vector<int64_t>& indices) const;

 private:
  absl::Status ComputePriors(const SensorConfig& sensor, const std::vector<KittiSequence>& seqs,
                             const std::function<void(int, int)>& progress);

  int past_ = 0;
  int future_ = 0;
  std::vector<torch::Tensor> frames_;           // per sequence: (N, H, W) float16
  std::vector<std::pair<int, int64_t>> index_;  // (sequence, first frame of the window)
  torch::Tensor priors_;                        // (windows, F, H, W) float16, or undefined
};

}  // namespace lidarcast
