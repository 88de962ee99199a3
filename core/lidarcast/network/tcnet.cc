#include "lidarcast/network/tcnet.h"

namespace lidarcast {
namespace {

constexpr double kLeakySlope = 0.01;

torch::Tensor LeakyRelu(const torch::Tensor& x) { return torch::leaky_relu(x, kLeakySlope); }

using Triple = std::array<int64_t, 3>;

CustomConv3d MakeConv(int64_t in, int64_t out, Triple kernel, Triple stride, Triple padding,
                      bool bias, bool circular) {
  return CustomConv3d(
      std::make_shared<CustomConv3dImpl>(in, out, kernel, stride, padding, bias, circular));
}

}  // namespace

CustomConv3dImpl::CustomConv3dImpl(int64_t in, int64_t out, std::array<int64_t, 3> kernel,
                                   std::array<int64_t, 3> stride, std::array<int64_t, 3> pad,
                                   bool bias, bool circular_width)
    : padding(pad), circular(circular_width) {
  conv = register_module(
      "conv", torch::nn::Conv3d(torch::nn::Conv3dOptions(in, out, {kernel[0], kernel[1], kernel[2]})
                                    .stride({stride[0], stride[1], stride[2]})
                                    .bias(bias)));
}

torch::Tensor CustomConv3dImpl::Pad(const torch::Tensor& x) const {
  if (padding[0] == 0 && padding[1] == 0 && padding[2] == 0) return x;
  torch::Tensor out = x;
  if (circular && padding[2] > 0) {
    const int64_t w = x.size(4);
    const int64_t p = padding[2];
    out = torch::cat({x.narrow(4, w - p, p), x, x.narrow(4, 0, p)}, 4);
    return torch::constant_pad_nd(out, {0, 0, padding[1], padding[1], padding[0], padding[0]});
  }
  return torch::constant_pad_nd(
      out, {padding[2], padding[2], padding[1], padding[1], padding[0], padding[0]});
}

torch::Tensor CustomConv3dImpl::forward(const torch::Tensor& x) { return conv->forward(Pad(x)); }

NormalizationImpl::NormalizationImpl(NormKind k, int64_t channels, int64_t groups) : kind(k) {
  switch (kind) {
    case NormKind::kBatch:
      batch = register_module("norm", torch::nn::BatchNorm3d(channels));
      break;
    case NormKind::kGroup:
      group = register_module("norm", torch::nn::GroupNorm(groups, channels));
      break;
    case NormKind::kInstance:
      instance = register_module(
          "norm",
          torch::nn::InstanceNorm3d(torch::nn::InstanceNorm3dOptions(channels).affine(true)));
      break;
    case NormKind::kNone:
      break;
  }
}

torch::Tensor NormalizationImpl::forward(const torch::Tensor& x) {
  switch (kind) {
    case NormKind::kBatch:
      return batch->forward(x);
    case NormKind::kGroup:
      return group->forward(x);
    case NormKind::kInstance:
      return instance->forward(x);
    case NormKind::kNone:
      return x;
  }
  return x;
}

DownBlockImpl::DownBlockImpl(const NetworkConfig& c, int stage) : skip(c.has_skip(stage)) {
  const int64_t in = c.channels[stage];
  const int64_t out = c.channels[stage + 1];
  const int64_t t = c.temporal_kernels[stage];
  conv0 = register_module(
      "conv0", MakeConv(in, in, {3, 3, 3}, {1, 1, 1}, {1, 1, 1}, false, c.circular_padding));
  norm0 = register_module("norm0", Normalization(c.norm, in, c.norm_groups));
  conv1 = register_module(
      "conv1", MakeConv(in, out, {t, c.stride_h, c.stride_w}, {1, c.stride_h, c.stride_w},
                        {0, 0, 0}, false, c.circular_padding));
  norm1 = register_module("norm1", Normalization(c.norm, out, c.norm_groups));
}

torch::Tensor DownBlockImpl::forward(const torch::Tensor& x) {
  torch::Tensor y = LeakyRelu(norm0->forward(conv0->forward(x)));
  return LeakyRelu(norm1->forward(conv1->forward(y)));
}

UpBlockImpl::UpBlockImpl(const NetworkConfig& c, int stage) : skip(c.has_skip(stage)) {
  const int64_t in = c.channels[stage + 1];
  const int64_t out = c.channels[stage];
  const int64_t t = c.temporal_kernels[stage];
  if (skip) {
    conv_skip = register_module("conv_skip", MakeConv(2 * in, in, {3, 3, 3}, {1, 1, 1}, {1, 1, 1},
                                                      false, c.circular_padding));
    norm_skip = register_module("norm_skip", Normalization(c.norm, in, c.norm_groups));
  }
  conv0 =
      register_module("conv0", torch::nn::ConvTranspose3d(torch::nn::ConvTranspose3dOptions(
                                                              in, in, {t, c.stride_h, c.stride_w})
                                                              .stride({1, c.stride_h, c.stride_w})
                                                              .bias(false)));
  norm0 = register_module("norm0", Normalization(c.norm, in, c.norm_groups));
  conv1 = register_module(
      "conv1", MakeConv(in, out, {3, 3, 3}, {1, 1, 1}, {1, 1, 1}, false, c.circular_padding));
  norm1 = register_module("norm1", Normalization(c.norm, out, c.norm_groups));
}

torch::Tensor UpBlockImpl::forward(const torch::Tensor& x, const torch::Tensor& skip_input) {
  torch::Tensor y = x;
  if (skip) y = LeakyRelu(norm_skip->forward(conv_skip->forward(torch::cat({y, skip_input}, 1))));
  y = LeakyRelu(norm0->forward(conv0->forward(y)));
  return LeakyRelu(norm1->forward(conv1->forward(y)));
}

TCNetImpl::TCNetImpl(const NetworkConfig& c) : config_(c) {
  const int64_t inputs = c.network_inputs();
  input_layer = register_module("input_layer", MakeConv(inputs, c.channels[0], {1, 1, 1}, {1, 1, 1},
                                                        {0, 0, 0}, true, c.circular_padding));
  DownLayers = register_module("DownLayers", torch::nn::ModuleList());
  for (int s = 0; s < c.stages(); ++s) DownLayers->push_back(DownBlock(c, s));
  UpLayers = register_module("UpLayers", torch::nn::ModuleList());
  for (int s = c.stages() - 1; s >= 0; --s) UpLayers->push_back(UpBlock(c, s));
  output_layer =
      register_module("output_layer", MakeConv(c.channels[0], c.network_outputs(), {1, 1, 1},
                                               {1, 1, 1}, {0, 0, 0}, true, c.circular_padding));
  mean = register_buffer("mean", torch::tensor(std::vector<float>(c.mean.begin(), c.mean.end())));
  std = register_buffer("std", torch::tensor(std::vector<float>(c.std.begin(), c.std.end())));
}

torch::Tensor TCNetImpl::Standardize(const torch::Tensor& past, const torch::Tensor& prior) const {
  // Picked on the device (no index tensor copied from the host), so that a CUDA graph can
  // capture the whole pass.
  std::vector<torch::Tensor> means, stds;
  for (int c : config_.input_channels()) {
    means.push_back(mean[c]);
    stds.push_back(std[c]);
  }
  const torch::Tensor m = torch::stack(means).view({1, -1, 1, 1, 1});
  const torch::Tensor s = torch::stack(stds).view({1, -1, 1, 1, 1});
  const torch::Tensor valid = past != -1.0;
  torch::Tensor x = torch::where(valid, (past - m) / s, torch::zeros({}, past.options()));
  if (config_.prior != PriorKind::kNone) {
    const torch::Tensor p =
        torch::where(prior > 0, (prior - mean[kRangeChannel]) / std[kRangeChannel],
                     torch::zeros({}, prior.options()));
    x = torch::cat({x, p.unsqueeze(1)}, 1);
  }
  return FoldColumns(x, config_.column_fold);
}

torch::Tensor FoldColumns(const torch::Tensor& x, int fold) {
  if (fold == 1) return x;
  const int64_t b = x.size(0), c = x.size(1), t = x.size(2), h = x.size(3), w = x.size(4);
  return x.reshape({b, c, t, h, w / fold, fold})
      .permute({0, 1, 5, 2, 3, 4})
      .reshape({b, c * fold, t, h, w / fold});
}

torch::Tensor UnfoldColumns(const torch::Tensor& x, int fold) {
  if (fold == 1) return x;
  const int64_t b = x.size(0), c = x.size(1) / fold, t = x.size(2), h = x.size(3), w = x.size(4);
  return x.reshape({b, c, fold, t, h, w})
      .permute({0, 1, 3, 4, 5, 2})
      .reshape({b, c, t, h, w * fold});
}

torch::Tensor TCNetImpl::Logits(const torch::Tensor& standardized) {
  torch::Tensor x = input_layer->forward(standardized);
  std::vector<torch::Tensor> skips;
  for (const auto& layer : *DownLayers) {
    auto block = layer->as<DownBlockImpl>();
    x = block->forward(x);
    if (block->skip) skips.push_back(x);
  }
  for (const auto& layer : *UpLayers) {
    auto block = layer->as<UpBlockImpl>();
    if (block->skip) {
      x = block->forward(x, skips.back());
      skips.pop_back();
    } else {
      x = block->forward(x);
    }
  }
  return output_layer->forward(x);
}

TCNetOutput TCNetImpl::forward(const torch::Tensor& past, const torch::Tensor& prior) {
  return MapOutputs(Logits(Standardize(past, prior)), config_, prior, past);
}

TCNetOutput MapOutputs(const torch::Tensor& folded_logits, const NetworkConfig& c,
                       const torch::Tensor& prior, const torch::Tensor& past) {
  const torch::Tensor logits = UnfoldColumns(folded_logits, c.column_fold);
  TCNetOutput out;
  const torch::Tensor c0 = logits.select(1, 0);
  out.mask_logits = logits.select(1, 1);
  if (c.prior == PriorKind::kNone) {
    out.range = c.min_range_m + torch::sigmoid(c0) * (c.max_range_m - c.min_range_m);
    return out;
  }
  const torch::Tensor has_point = prior > 0;
  const torch::Tensor newest = past.select(1, 0).select(1, -1).unsqueeze(1);  // (B, 1, H, W)
  const torch::Tensor base = torch::where(
      has_point, prior,
      torch::where(newest > 0, newest, torch::full({}, c.mean[kRangeChannel], prior.options())));
  out.range = torch::clamp(base + kPriorRangeScaleM * c0, c.min_range_m, c.max_range_m);
  out.mask_logits =
      out.mask_logits + torch::where(has_point, torch::full({}, kPriorMaskLogit, c0.options()),
                                     torch::full({}, -kPriorMaskLogit, c0.options()));
  return out;
}

}  // namespace lidarcast
