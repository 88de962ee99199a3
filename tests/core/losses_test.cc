#include "lidarcast/train/losses.h"

#include <gtest/gtest.h>

#include "lidarcast/geometry/chamfer.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/network/range_tensor.h"

namespace lidarcast {
namespace {

TEST(Losses, RangeLossIgnoresPixelsWithoutTruth) {
  const torch::Tensor pred = torch::tensor({10.0f, 20.0f, 30.0f, 40.0f}).view({1, 1, 2, 2});
  const torch::Tensor gt = torch::tensor({12.0f, -1.0f, 27.0f, -1.0f}).view({1, 1, 2, 2});
  // (2 + 0 + 3 + 0) / 4 pixels.
  EXPECT_FLOAT_EQ(RangeLoss(pred, gt).item<float>(), 1.25f);
}

TEST(Losses, MaskLossIsBinaryCrossEntropyAgainstValidity) {
  const torch::Tensor logits = torch::tensor({2.0f, -1.0f}).view({1, 1, 1, 2});
  const torch::Tensor gt = torch::tensor({5.0f, 7.0f}).view({1, 1, 1, 2});
  const float expected = (std::log1p(std::exp(-2.0f)) + std::log1p(std::exp(1.0f))) / 2.0f;
  EXPECT_NEAR(MaskLoss(logits, gt).item<float>(), expected, 1e-6);
}

TEST(Losses, ChamferLossEqualsTheExactDistanceAndHasGradients) {
  SensorConfig s = *SensorPreset("hdl64e");
  s.height = 16;
  s.width = 128;
  const RangeProjector projector = *RangeProjector::Create(s);
  const torch::Tensor dirs = PixelDirectionTensor(projector, PixelAnchor::kCenter);
  torch::manual_seed(1);
  torch::Tensor pred = (torch::rand({1, 2, 16, 128}) * 30 + 2).requires_grad_(true);
  const torch::Tensor logits =
      torch::where(torch::rand({1, 2, 16, 128}) < 0.7, torch::full({1, 2, 16, 128}, 3.0),
                   torch::full({1, 2, 16, 128}, -3.0));
  torch::Tensor gt = torch::rand({1, 2, 16, 128}) * 30 + 2;
  gt = torch::where(torch::rand_like(gt) < 0.2, torch::full_like(gt, -1.0), gt);
  const torch::Tensor loss = ChamferLoss(pred, logits, gt, dirs);
  double expected = 0;
  for (int f = 0; f < 2; ++f) {
    const torch::Tensor p = pred.detach()[0][f].contiguous();
    const torch::Tensor m = torch::sigmoid(logits[0][f]).contiguous();
    const torch::Tensor g = gt[0][f].contiguous();
    const PointCloud a = projector.Reproject(absl::MakeConstSpan(p.data_ptr<float>(), 2048),
                                             absl::MakeConstSpan(m.data_ptr<float>(), 2048));
    const PointCloud b = projector.Reproject(absl::MakeConstSpan(g.data_ptr<float>(), 2048));
    expected += ChamferDistance(a.points, b.points)->distance / 2;
  }
  EXPECT_NEAR(loss.item<double>(), expected, 1e-4 * expected);
  loss.backward();
  EXPECT_GT(pred.grad().abs().sum().item<float>(), 0.0f);
  // Sampled: all points when there are fewer than the cap; a subset (larger distances to a
  // sparser cloud) with gradients when there are more.
  EXPECT_NEAR(ChamferLoss(pred, logits, gt, dirs, 0.5f, 4096).item<double>(), expected,
              1e-4 * expected);
  const torch::Tensor sampled = ChamferLoss(pred, logits, gt, dirs, 0.5f, 300);
  EXPECT_GT(sampled.item<double>(), expected);
  pred.grad().zero_();
  sampled.backward();
  EXPECT_GT(pred.grad().abs().sum().item<float>(), 0.0f);
  // Nothing predicted: no term, a zero loss.
  EXPECT_EQ(ChamferLoss(pred, torch::full_like(logits, -5.0), gt, dirs).item<float>(), 0.0f);
}

}  // namespace
}  // namespace lidarcast
