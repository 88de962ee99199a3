// MapOutputs (tcnet.h) and the engine's mask probability for a model with a prior whose logits
// are the same for every window (its output layer is zero, as a fusion model's): the per-pixel
// parts are computed once, by the same tensor operations, and each window's frames are then
// mapped pixel by pixel without tensors (no copies into and out of LibTorch, no waiting OpenMP
// threads spinning on the cores the priors need).
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "lidarcast/model/network_config.h"

namespace lidarcast {

class ConstantPriorOutputs {
 public:
  // logits: (1, 2 * column_fold, F, H, W / column_fold), the network's output for any window.
  ConstantPriorOutputs(const torch::Tensor& logits, const NetworkConfig& config);

  int frames() const { return frames_; }
  // Frame f's range and mask probability (H * W each) from the prior's frame f and the newest
  // past range image, as MapOutputs and torch::sigmoid give them. range may be prior (in place).
  void Map(int frame, const float* prior, const float* newest, float* range,
           float* mask_prob) const;

 private:
  int frames_ = 0;
  int64_t pixels_ = 0;
  float mean_range_, min_range_, max_range_;
  std::vector<float> offset_;      // F * H * W: kPriorRangeScaleM * c0
  std::vector<float> with_point_;  // sigmoid(c1 + kPriorMaskLogit)
  std::vector<float> no_point_;    // sigmoid(c1 - kPriorMaskLogit)
};

}  // namespace lidarcast
