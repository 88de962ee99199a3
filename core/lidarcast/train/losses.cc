#include "lidarcast/train/losses.h"

#include "lidarcast/geometry/point_kd_tree.h"

namespace lidarcast {
namespace {

std::vector<Eigen::Vector3f> ToPoints(const torch::Tensor& xyz) {  // (N, 3) CPU float
  const torch::Tensor c = xyz.detach().to(torch::kCPU, torch::kFloat).contiguous();
  std::vector<Eigen::Vector3f> out(c.size(0));
  std::memcpy(static_cast<void*>(out.data()), c.data_ptr<float>(), out.size() * 3 * sizeof(float));
  return out;
}

torch::Tensor NearestIndex(const std::vector<Eigen::Vector3f>& cloud,
                           const std::vector<Eigen::Vector3f>& queries) {
  PointKdTree tree(cloud);
  const std::vector<Neighbor> nn = tree.NearestAll(queries);
  std::vector<int64_t> index(nn.size());
  for (size_t i = 0; i < nn.size(); ++i) index[i] = nn[i].index;
  return torch::tensor(index, torch::kLong);
}

}  // namespace

torch::Tensor RangeLoss(const torch::Tensor& pred_range, const torch::Tensor& gt_range) {
  const torch::Tensor valid = gt_range > 0;
  return torch::where(valid, (pred_range - gt_range).abs(), torch::zeros_like(pred_range)).mean();
}

torch::Tensor MaskLoss(const torch::Tensor& mask_logits, const torch::Tensor& gt_range) {
  return torch::binary_cross_entropy_with_logits(mask_logits,
                                                 (gt_range > 0).to(mask_logits.dtype()));
}

torch::Tensor WeightedMaskLoss(const torch::Tensor& mask_logits, const torch::Tensor& gt_range,
                               const torch::Tensor& weight) {
  return torch::binary_cross_entropy_with_logits(
      mask_logits, (gt_range > 0).to(mask_logits.dtype()), weight.to(mask_logits.device()));
}

torch::Tensor ChamferLoss(const torch::Tensor& pred_range, const torch::Tensor& mask_logits,
                          const torch::Tensor& gt_range, const torch::Tensor& directions,
                          float mask_threshold, int64_t max_points) {
  // At most max_points of each cloud, drawn at random (0: all): the sampled Chamfer distance,
  // which keeps the loss affordable at 64 x 2048.
  auto sampled = [max_points](const torch::Tensor& points) {
    if (max_points <= 0 || points.size(0) <= max_points) return points;
    return points.index_select(
        0,
        torch::randperm(points.size(0), torch::kLong).narrow(0, 0, max_points).to(points.device()));
  };
  const torch::Tensor dirs = directions.to(pred_range.device());
  const torch::Tensor keep = torch::sigmoid(mask_logits.detach()) >= mask_threshold;
  std::vector<torch::Tensor> terms;
  for (int64_t b = 0; b < pred_range.size(0); ++b) {
    for (int64_t f = 0; f < pred_range.size(1); ++f) {
      const torch::Tensor pred_mask = keep[b][f] & (pred_range[b][f].detach() > 0);
      const torch::Tensor gt_mask = gt_range[b][f] > 0;
      if (pred_mask.sum().item<int64_t>() == 0 || gt_mask.sum().item<int64_t>() == 0) continue;
      const torch::Tensor pred =
          sampled((pred_range[b][f].unsqueeze(-1) * dirs).index({pred_mask}));
      const torch::Tensor gt = sampled((gt_range[b][f].unsqueeze(-1) * dirs).index({gt_mask}));
      const std::vector<Eigen::Vector3f> p = ToPoints(pred), g = ToPoints(gt);
      const torch::Tensor to_gt = NearestIndex(g, p).to(pred.device());
      const torch::Tensor to_pred = NearestIndex(p, g).to(pred.device());
      const torch::Tensor d1 = (pred - gt.index_select(0, to_gt)).pow(2).sum(1).mean();
      const torch::Tensor d2 = (gt - pred.index_select(0, to_pred)).pow(2).sum(1).mean();
      terms.push_back(d1 + d2);
    }
  }
  if (terms.empty()) return torch::zeros({}, pred_range.options());
  return torch::stack(terms).mean();
}

}  // namespace lidarcast
