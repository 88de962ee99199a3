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

struct FoldedConv {
  torch::Tensor weight;  // (O, I, KD, KH, KW), float32 on the CPU
  torch::Tensor bias;    // (O)
};

// A convolution with the batch norm after it folded in (norm may be empty or unfoldable: then
// only the convolution's own weights and bias).
FoldedConv FoldConv(CustomConv3dImpl& conv, const Normalization& norm);

}  // namespace lidarcast
