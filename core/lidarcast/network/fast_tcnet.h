// TCNet's forward pass rebuilt for inference: batch norm folded into the convolution weights,
// convolutions run through oneDNN on the CPU (at::mkldnn_convolution), transposed convolutions
// turned into a temporal convolution plus a depth-to-space rearrangement (this LibTorch has no
// oneDNN transposed convolution), activations applied in place. Equal to TCNet's eval-mode
// forward to float rounding. Stateless while running: safe for concurrent callers.
#pragma once

#include <torch/torch.h>

#include <array>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/network/tcnet.h"

namespace lidarcast {

struct FastOptions {
  bool use_onednn = true;                // CPU only; CUDA uses cuDNN through at::conv3d
  torch::Dtype dtype = torch::kFloat32;  // kBFloat16 (CPU with AVX-512 BF16, CUDA) or kHalf (CUDA)
  // Activations and weights channels-last (NDHWC), the layout of cuDNN's tensor-core kernels;
  // without oneDNN only (oneDNN picks its own layout).
  bool channels_last = false;
};

class FastTCNet {
 public:
  // net must be in eval mode (its batch-norm statistics are folded in).
  static absl::StatusOr<FastTCNet> Build(TCNet& net, const torch::Device& device,
                                         const FastOptions& options = {});
  // Same as TCNet::Logits: (B, C, P, H, W) standardised input to (B, 2, F, H, W), in float32.
  torch::Tensor Logits(const torch::Tensor& standardized) const;

 private:
  struct Conv {
    torch::Tensor weight;
    torch::Tensor bias;
    std::array<int64_t, 3> padding{0, 0, 0};
    std::array<int64_t, 3> stride{1, 1, 1};
    bool circular = false;
    // A transposed convolution run as a temporal convolution: the spatial up-sampling factors.
    int64_t up_h = 0;
    int64_t up_w = 0;
    Normalization norm{nullptr};  // group / instance norm, which cannot be folded
    bool activation = true;
  };
  struct Stage {
    Conv first;   // encoder: conv0; decoder: conv_skip (when skip)
    Conv second;  // encoder: conv1; decoder: the transposed conv0
    Conv third;   // decoder: conv1
    bool skip = false;
    bool has_first = true;
  };

  torch::Tensor Run(const Conv& conv, torch::Tensor x) const;
  static absl::StatusOr<Conv> FromConv(CustomConv3dImpl& conv, const Normalization& norm,
                                       bool activation, const torch::Device& device,
                                       const FastOptions& options);
  static absl::StatusOr<Conv> FromTransposed(torch::nn::ConvTranspose3dImpl& conv,
                                             const Normalization& norm, const torch::Device& device,
                                             const FastOptions& options);

  FastOptions options_;
  bool onednn_ = false;
  Conv input_;
  std::vector<Stage> down_;
  std::vector<Stage> up_;
  Conv output_;
};

}  // namespace lidarcast
