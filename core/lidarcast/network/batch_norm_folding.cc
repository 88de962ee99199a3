#include "lidarcast/network/batch_norm_folding.h"

namespace lidarcast {

std::pair<torch::Tensor, torch::Tensor> BatchNormAffine(const Normalization& norm,
                                                        int64_t channels) {
  if (norm.is_empty() || norm->kind != NormKind::kBatch) {
    return {torch::ones({channels}), torch::zeros({channels})};
  }
  const auto& bn = norm->batch;
  const torch::Tensor var = bn->running_var.detach().to(torch::kCPU, torch::kFloat);
  const torch::Tensor scale =
      bn->weight.detach().to(torch::kCPU, torch::kFloat) / torch::sqrt(var + bn->options.eps());
  return {scale, bn->bias.detach().to(torch::kCPU, torch::kFloat) -
                     bn->running_mean.detach().to(torch::kCPU, torch::kFloat) * scale};
}

bool Foldable(const Normalization& norm) {
  return norm.is_empty() || norm->kind == NormKind::kBatch || norm->kind == NormKind::kNone;
}

FoldedConv FoldConv(CustomConv3dImpl& conv, const Normalization& norm) {
  const torch::Tensor w = conv.conv->weight.detach().to(torch::kCPU, torch::kFloat);
  const int64_t co = w.size(0);
  const torch::Tensor b = conv.conv->bias.defined()
                              ? conv.conv->bias.detach().to(torch::kCPU, torch::kFloat)
                              : torch::zeros({co});
  auto [scale, shift] = BatchNormAffine(norm, co);
  return {(w * scale.view({-1, 1, 1, 1, 1})).contiguous(), b * scale + shift};
}

}  // namespace lidarcast
