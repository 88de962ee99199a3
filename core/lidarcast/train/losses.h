// The paper's training losses on range images, as the reference defines them.
#pragma once

#include <torch/torch.h>

namespace lidarcast {

// L1 of predicted against true range, averaged over all pixels; pixels without a true point
// (range -1) contribute zero. pred, gt: (B, F, H, W).
torch::Tensor RangeLoss(const torch::Tensor& pred_range, const torch::Tensor& gt_range);

// Binary cross-entropy of the mask logits against "the pixel holds a true point", mean over all.
torch::Tensor MaskLoss(const torch::Tensor& mask_logits, const torch::Tensor& gt_range);
// The same with a weight per pixel (same shape), averaged over all pixels.
torch::Tensor WeightedMaskLoss(const torch::Tensor& mask_logits, const torch::Tensor& gt_range,
                               const torch::Tensor& weight);

// Chamfer distance per (sample, step) between the masked, re-projected prediction and the true
// points, averaged; differentiable in the predicted ranges (nearest neighbours are found on
// detached points with a KD-tree, the distances are computed in LibTorch). directions: (H, W, 3).
// Frames where either cloud is empty are skipped; returns zero when all are.
torch::Tensor ChamferLoss(const torch::Tensor& pred_range, const torch::Tensor& mask_logits,
                          const torch::Tensor& gt_range, const torch::Tensor& directions,
                          float mask_threshold = 0.5f, int64_t max_points = 0);

}  // namespace lidarcast
