// TCNet's inference forward as one oneDNN graph on the CPU: batch norm folded into the weights,
// activations channels-last (ndhwc) in bf16 or fp32 from the input to the output, the leaky ReLU
// fused into each convolution, transposed convolutions as oneDNN deconvolutions, and each batch
// size's primitives built once. FastTCNet's ATen path instead converts every activation to
// oneDNN's blocked layout and back around each convolution and runs activations, circular
// padding and depth-to-space as separate passes; at 64 x 512 this graph takes a third of its time
// (docs/PERFORMANCE.md, issue 15). Equal to TCNet's eval-mode forward to float rounding.
#pragma once

#include <torch/torch.h>

#include <memory>

#include "absl/status/statusor.h"
#include "lidarcast/network/tcnet.h"

namespace lidarcast {

// Whether this build has the oneDNN graph (CMake found Debian's libdnnl-dev, oneDNN 2.x).
bool OneDnnGraphAvailable();

class OneDnnTCNet {
 public:
  // net must be in eval mode; dtype kFloat32 or kBFloat16 (CPUs with AVX-512 BF16). Models with
  // group or instance norm, which cannot be folded, are refused (UNIMPLEMENTED). A batch whose
  // activations would take more than arena_budget_bytes runs in chunks that fit: past the
  // caching allocator's bound, every call would fault in fresh pages (at 64 x 2048 that made 8
  // sensors slower than 1: docs/PERFORMANCE.md, issue 15).
  static absl::StatusOr<std::unique_ptr<OneDnnTCNet>> Build(
      TCNet& net, torch::Dtype dtype, int64_t arena_budget_bytes = int64_t{256} << 20);
  ~OneDnnTCNet();
  OneDnnTCNet(const OneDnnTCNet&) = delete;
  OneDnnTCNet& operator=(const OneDnnTCNet&) = delete;

  // Same as TCNet::Logits: (B, C, P, H, W) standardised float32 input on the CPU to
  // (B, 2, F, H, W) float32. Safe to call from several threads at once (each call takes a plan
  // of its own). Throws c10::Error on failure, as LibTorch calls do.
  torch::Tensor Logits(const torch::Tensor& standardized) const;

  // Plans (primitives of one batch size) built so far, for tests and logs.
  int plans_built() const;

 private:
  struct Impl;
  explicit OneDnnTCNet(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace lidarcast
