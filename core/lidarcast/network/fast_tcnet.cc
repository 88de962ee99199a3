#include "lidarcast/network/fast_tcnet.h"

#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/network/batch_norm_folding.h"

namespace lidarcast {
namespace {

constexpr double kLeakySlope = 0.01;

at::MemoryFormat MemoryFormat(const FastOptions& options) {
  return options.channels_last ? at::MemoryFormat::ChannelsLast3d : at::MemoryFormat::Contiguous;
}

}  // namespace

absl::StatusOr<FastTCNet::Conv> FastTCNet::FromConv(CustomConv3dImpl& conv,
                                                    const Normalization& norm, bool activation,
                                                    const torch::Device& device,
                                                    const FastOptions& options) {
  torch::NoGradGuard no_grad;
  Conv out;
  const FoldedConv folded = FoldConv(conv, norm);
  out.weight = folded.weight.to(device, options.dtype).contiguous(MemoryFormat(options));
  out.bias = folded.bias.to(device, options.dtype);
  out.padding = conv.padding;
  const auto stride = conv.conv->options.stride();
  out.stride = {(*stride)[0], (*stride)[1], (*stride)[2]};
  out.circular = conv.circular;
  out.activation = activation;
  if (!Foldable(norm)) {
    out.norm = norm;
    out.norm->to(device, options.dtype);
  }
  return out;
}

absl::StatusOr<FastTCNet::Conv> FastTCNet::FromTransposed(torch::nn::ConvTranspose3dImpl& conv,
                                                          const Normalization& norm,
                                                          const torch::Device& device,
                                                          const FastOptions& options) {
  torch::NoGradGuard no_grad;
  // ConvTranspose3d weight: (Cin, Cout, t, sh, sw). With stride (1, sh, sw) and no padding it
  // equals a convolution over time with the kernel flipped in time and t - 1 frames of zero
  // padding, producing Cout * sh * sw channels that a depth-to-space step spreads over (sh, sw).
  const torch::Tensor w = conv.weight.detach().to(torch::kCPU, torch::kFloat);
  const int64_t ci = w.size(0), co = w.size(1), t = w.size(2), sh = w.size(3), sw = w.size(4);
  torch::Tensor k = w.flip({2}).permute({1, 3, 4, 0, 2}).reshape({co * sh * sw, ci, t, 1, 1});
  auto [scale, shift] = BatchNormAffine(norm, co);
  const torch::Tensor row_scale = scale.repeat_interleave(sh * sw);
  Conv out;
  out.weight = (k * row_scale.view({-1, 1, 1, 1, 1}))
                   .to(device, options.dtype)
                   .contiguous(MemoryFormat(options));
  out.bias = shift.repeat_interleave(sh * sw).to(device, options.dtype);
  out.padding = {t - 1, 0, 0};
  out.up_h = sh;
  out.up_w = sw;
  out.circular = false;
  if (!Foldable(norm)) {
    out.norm = norm;
    out.norm->to(device, options.dtype);
  }
  return out;
}

absl::StatusOr<FastTCNet> FastTCNet::Build(TCNet& net, const torch::Device& device,
                                           const FastOptions& options) {
  if (net->is_training())
    return absl::FailedPreconditionError("FastTCNet needs the net in eval mode");
  if (options.dtype == torch::kHalf && !device.is_cuda()) {
    return absl::InvalidArgumentError("fp16 is offered on CUDA only; use bf16 on the CPU");
  }
  FastTCNet fast;
  fast.options_ = options;
  fast.onednn_ = options.use_onednn && device.is_cpu() && at::hasMKLDNN();
  if (fast.onednn_) fast.options_.channels_last = false;
  auto conv = [&](CustomConv3d& layer, const Normalization& norm, bool act) {
    return FromConv(*layer, norm, act, device, options);
  };
  LIDARCAST_ASSIGN_OR_RETURN(Conv input, conv(net->input_layer, Normalization(nullptr), false));
  fast.input_ = input;
  for (const auto& layer : *net->DownLayers) {
    auto block = layer->as<DownBlockImpl>();
    Stage stage;
    stage.skip = block->skip;
    absl::StatusOr<Conv> a = conv(block->conv0, block->norm0, true);
    absl::StatusOr<Conv> b = conv(block->conv1, block->norm1, true);
    if (!a.ok() || !b.ok()) return a.ok() ? b.status() : a.status();
    stage.first = *a;
    stage.second = *b;
    fast.down_.push_back(std::move(stage));
  }
  for (const auto& layer : *net->UpLayers) {
    auto block = layer->as<UpBlockImpl>();
    Stage stage;
    stage.skip = block->skip;
    stage.has_first = block->skip;
    if (block->skip) {
      LIDARCAST_ASSIGN_OR_RETURN(Conv a, conv(block->conv_skip, block->norm_skip, true));
      stage.first = a;
    }
    absl::StatusOr<Conv> b = FromTransposed(*block->conv0, block->norm0, device, options);
    absl::StatusOr<Conv> d = conv(block->conv1, block->norm1, true);
    if (!b.ok() || !d.ok()) return b.ok() ? d.status() : b.status();
    stage.second = *b;
    stage.third = *d;
    fast.up_.push_back(std::move(stage));
  }
  LIDARCAST_ASSIGN_OR_RETURN(Conv output, conv(net->output_layer, Normalization(nullptr), false));
  fast.output_ = output;
  return fast;
}

torch::Tensor FastTCNet::Run(const Conv& conv, torch::Tensor x) const {
  std::array<int64_t, 3> pad = conv.padding;
  if (conv.circular && pad[2] > 0) {
    const int64_t w = x.size(4);
    x = torch::cat({x.narrow(4, w - pad[2], pad[2]), x, x.narrow(4, 0, pad[2])}, 4);
    pad[2] = 0;
  }
  torch::Tensor y =
      onednn_ ? at::mkldnn_convolution(x, conv.weight, conv.bias, pad, conv.stride, {1, 1, 1}, 1)
              : at::conv3d(x, conv.weight, conv.bias, conv.stride, pad);
  if (conv.up_h > 0) {
    const int64_t b = y.size(0), t = y.size(2), h = y.size(3), w = y.size(4);
    const int64_t co = y.size(1) / (conv.up_h * conv.up_w);
    const torch::Tensor split = y.view({b, co, conv.up_h, conv.up_w, t, h, w});
    if (options_.channels_last) {
      // Written straight into NDHWC order (b, t, H, W, co), then viewed as (b, co, t, H, W).
      y = split.permute({0, 4, 5, 2, 6, 3, 1})
              .reshape({b, t, h * conv.up_h, w * conv.up_w, co})
              .permute({0, 4, 1, 2, 3});
    } else {
      y = split.permute({0, 1, 4, 5, 2, 6, 3}).reshape({b, co, t, h * conv.up_h, w * conv.up_w});
    }
  }
  if (!conv.norm.is_empty()) y = conv.norm.ptr()->forward(y);
  if (conv.activation) y = at::leaky_relu_(y, kLeakySlope);
  return y;
}

torch::Tensor FastTCNet::Logits(const torch::Tensor& standardized) const {
  torch::Tensor x = Run(input_, standardized.to(options_.dtype).contiguous(MemoryFormat(options_)));
  std::vector<torch::Tensor> skips;
  for (const Stage& s : down_) {
    x = Run(s.second, Run(s.first, x));
    if (s.skip) skips.push_back(x);
  }
  for (const Stage& s : up_) {
    if (s.skip) {
      x = Run(s.first, torch::cat({x, skips.back()}, 1));
      skips.pop_back();
    }
    x = Run(s.third, Run(s.second, x));
  }
  return Run(output_, x).to(torch::kFloat).contiguous();
}

}  // namespace lidarcast
