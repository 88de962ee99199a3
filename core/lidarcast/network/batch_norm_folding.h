// Folding an eval-mode batch norm into the convolution before it, for inference.
#pragma once

#include <torch/torch.h>

#include <utility>

#include "lidarcast/network/tcnet.h"

namespace lidarcast {

// Per-output-channel scale and shift of an eval-mode batch norm (identity without one), float32.
std::pair<torch::Tensor, torch::Tensor> BatchNormAffine(const Normalization& norm,
                                                        int64_t channels);

// Whether the normalisation can be folded (batch norm or none); group and instance norms cannot.
bool Foldable(const Normalization& norm);

}  // namespace lidarcast
