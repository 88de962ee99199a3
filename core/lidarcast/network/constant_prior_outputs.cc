#include "lidarcast/network/constant_prior_outputs.h"

#include <algorithm>

#include "lidarcast/network/tcnet.h"

namespace lidarcast {
namespace {

std::vector<float> ToVector(const torch::Tensor& t) {
  const torch::Tensor c = t.to(torch::kCPU, torch::kFloat).contiguous();
  const float* p = c.data_ptr<float>();
  return {p, p + c.numel()};
}

}  // namespace

ConstantPriorOutputs::ConstantPriorOutputs(const torch::Tensor& logits, const NetworkConfig& c)
    : frames_(c.future_frames()),
      pixels_(static_cast<int64_t>(c.height) * c.width),
      mean_range_(c.mean[kRangeChannel]),
      min_range_(c.min_range_m),
      max_range_(c.max_range_m) {
  torch::NoGradGuard no_grad;
  const torch::Tensor unfolded = UnfoldColumns(logits, c.column_fold);  // (1, 2, F, H, W)
  const torch::Tensor c0 = unfolded.select(1, 0);
  const torch::Tensor c1 = unfolded.select(1, 1);
  // The operations of MapOutputs, then the engine's sigmoid, on the same float values.
  offset_ = ToVector(kPriorRangeScaleM * c0);
  with_point_ = ToVector(torch::sigmoid(c1 + torch::full({}, kPriorMaskLogit, c1.options())));
  no_point_ = ToVector(torch::sigmoid(c1 + torch::full({}, -kPriorMaskLogit, c1.options())));
}

void ConstantPriorOutputs::Map(int frame, const float* prior, const float* newest, float* range,
                               float* mask_prob) const {
  const size_t first = static_cast<size_t>(frame) * pixels_;
  const float* offset = offset_.data() + first;
  const float* with_point = with_point_.data() + first;
  const float* no_point = no_point_.data() + first;
  for (int64_t i = 0; i < pixels_; ++i) {
    const bool has = prior[i] > 0;
    const float base = has ? prior[i] : (newest[i] > 0 ? newest[i] : mean_range_);
    range[i] = std::min(std::max(base + offset[i], min_range_), max_range_);
    mask_prob[i] = has ? with_point[i] : no_point[i];
  }
}

}  // namespace lidarcast
