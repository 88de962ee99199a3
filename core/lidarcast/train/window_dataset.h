// Training and evaluation samples from recorded drives (KITTI sequences, PCD or PLY folders, ROS
// bags): P past and F future range images, one frame apart, projected once and kept in memory.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/drive/recorded_drive.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/geometry/sensor_config.h"
#include "lidarcast/model/network_config.h"

namespace lidarcast {

struct WindowSample {
  torch::Tensor past;    // (P, H, W), -1 at invalid pixels
  torch::Tensor future;  // (F, H, W)
};

struct WindowBatch {
  torch::Tensor past;    // (B, P, H, W)
  torch::Tensor future;  // (B, F, H, W)
  torch::Tensor prior;   // (B, F, H, W) when the dataset computed priors, else undefined
  // (B, F, H, W) when the dataset computed them: how much each pixel's point matters to the
  // Chamfer distance of the prior, in m^2 (capped at kMaxPriorDistance): where the prior has a
  // point, its squared distance to the nearest true point; elsewhere, where the truth has one,
  // that point's squared distance to the nearest point of the prior; 0 where neither has one.
  torch::Tensor prior_distance;
};

inline constexpr float kMaxPriorDistance = 9.0f;

// WindowBatch::prior_distance of one frame: prior and truth are range images of `projector`.
std::vector<float> PixelChamferWeights(const RangeProjector& projector,
                                       absl::Span<const float> prior,
                                       absl::Span<const float> truth);

// The batch seen in a mirror (y to -y): every range image's columns reversed.
WindowBatch MirroredBatch(const WindowBatch& batch);

class WindowDataset {
 public:
  // Projects every scan of the drives with `sensor`; progress(done, total) is called while it
  // does. With a prior, every window's prior prediction is computed once (from the drive's
  // poses where it has them) and kept too, and with prior_distances the Chamfer weight of each
  // of its pixels (WindowBatch::prior_distance).
  static absl::StatusOr<WindowDataset> Load(const std::vector<RecordedDrive>& drives,
                                            const SensorConfig& sensor, int past, int future,
                                            const std::function<void(int, int)>& progress = {},
                                            PriorKind prior = PriorKind::kNone,
                                            bool prior_distances = false);
  // The listed KITTI sequences of a dataset (dataset_root/sequences/NN).
  static absl::StatusOr<WindowDataset> Load(const std::filesystem::path& dataset_root,
                                            const std::vector<std::string>& sequences,
                                            const SensorConfig& sensor, int past, int future,
                                            const std::function<void(int, int)>& progress = {},
                                            PriorKind prior = PriorKind::kNone,
                                            bool prior_distances = false);

  int64_t size() const { return static_cast<int64_t>(index_.size()); }
  WindowSample Get(int64_t i) const;
  // Stacked samples (and their priors).
  WindowBatch Batch(const std::vector<int64_t>& indices) const;

 private:
  absl::Status ComputePriors(const SensorConfig& sensor, const std::vector<RecordedDrive>& drives,
                             const std::function<void(int, int)>& progress, bool distances);

  int past_ = 0;
  int future_ = 0;
  std::vector<torch::Tensor> frames_;           // per sequence: (N, H, W) float16
  std::vector<std::pair<int, int64_t>> index_;  // (sequence, first frame of the window)
  torch::Tensor priors_;                        // (windows, F, H, W) float16, or undefined
  torch::Tensor prior_distances_;               // the same, WindowBatch::prior_distance
};

}  // namespace lidarcast
