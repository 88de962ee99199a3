// TCNet in LibTorch: the reference implementation's modules with its parameter names, so that
// state dicts move between the two (REFERENCE.md lists the names).
#pragma once

#include <torch/torch.h>

#include <array>

#include "lidarcast/model/network_config.h"

namespace lidarcast {

// Conv3d whose padding is applied beforehand: circular along the width, zeros along height and
// time (or zeros everywhere). The convolution itself is the submodule "conv".
class CustomConv3dImpl : public torch::nn::Module {
 public:
  CustomConv3dImpl(int64_t in, int64_t out, std::array<int64_t, 3> kernel,
                   std::array<int64_t, 3> stride, std::array<int64_t, 3> padding, bool bias,
                   bool circular);
  torch::Tensor forward(const torch::Tensor& x);
  torch::Tensor Pad(const torch::Tensor& x) const;

  torch::nn::Conv3d conv{nullptr};
  std::array<int64_t, 3> padding;
  bool circular;
};
TORCH_MODULE(CustomConv3d);

// The normalisation layer, the submodule "norm" (absent for NormKind::kNone).
class NormalizationImpl : public torch::nn::Module {
 public:
  NormalizationImpl(NormKind kind, int64_t channels, int64_t groups);
  torch::Tensor forward(const torch::Tensor& x);

  NormKind kind;
  torch::nn::BatchNorm3d batch{nullptr};
  torch::nn::GroupNorm group{nullptr};
  torch::nn::InstanceNorm3d instance{nullptr};
};
TORCH_MODULE(Normalization);

class DownBlockImpl : public torch::nn::Module {
 public:
  DownBlockImpl(const NetworkConfig& config, int stage);
  torch::Tensor forward(const torch::Tensor& x);

  CustomConv3d conv0{nullptr}, conv1{nullptr};
  Normalization norm0{nullptr}, norm1{nullptr};
  bool skip;
};
TORCH_MODULE(DownBlock);

class UpBlockImpl : public torch::nn::Module {
 public:
  // Mirrors encoder stage `stage`: from channels[stage + 1] back to channels[stage].
  UpBlockImpl(const NetworkConfig& config, int stage);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& skip_input = {});

  CustomConv3d conv_skip{nullptr}, conv1{nullptr};
  Normalization norm_skip{nullptr}, norm0{nullptr}, norm1{nullptr};
  torch::nn::ConvTranspose3d conv0{nullptr};
  bool skip;
};
TORCH_MODULE(UpBlock);

struct TCNetOutput {
  torch::Tensor range;        // (B, F, H, W), metres in [min_range, max_range]
  torch::Tensor mask_logits;  // (B, F, H, W)
};

class TCNetImpl : public torch::nn::Module {
 public:
  explicit TCNetImpl(const NetworkConfig& config);
  // past: (B, C, P, H, W) with the config's input channels, -1 at invalid pixels; prior (models
  // with one only): (B, F, H, W) ranges of the prior prediction, -1 where it has no point.
  TCNetOutput forward(const torch::Tensor& past, const torch::Tensor& prior = {});
  // Standardised input with invalid pixels at zero, as the reference feeds its first layer; the
  // prior, standardised like the range, is the last channel; folded by the config's column_fold.
  torch::Tensor Standardize(const torch::Tensor& past, const torch::Tensor& prior = {}) const;
  // The network's raw output channels (B, 2 * fold, F, H, W / fold) for a standardised input.
  torch::Tensor Logits(const torch::Tensor& standardized);

  const NetworkConfig& config() const { return config_; }

  CustomConv3d input_layer{nullptr}, output_layer{nullptr};
  torch::nn::ModuleList DownLayers, UpLayers;
  torch::Tensor mean, std;

 private:
  NetworkConfig config_;
};
TORCH_MODULE(TCNet);

// Space-to-depth along the width (see NetworkConfig::column_fold): (B, C, T, H, W) to
// (B, C * fold, T, H, W / fold) with channel c * fold + phase holding column w * fold + phase,
// and back. fold 1 returns the tensor itself.
torch::Tensor FoldColumns(const torch::Tensor& x, int fold);
torch::Tensor UnfoldColumns(const torch::Tensor& x, int fold);

// Range and mask logits from the raw output channels, as the reference maps them (or, for a
// model with a prior, as corrections of the prior: see PriorKind).
// past (B, C, P, H, W) is needed with a prior only.
TCNetOutput MapOutputs(const torch::Tensor& logits, const NetworkConfig& config,
                       const torch::Tensor& prior = {}, const torch::Tensor& past = {});

}  // namespace lidarcast
