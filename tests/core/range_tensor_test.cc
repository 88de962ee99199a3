#include "lidarcast/network/range_tensor.h"

#include <ATen/ATen.h>
#include <gtest/gtest.h>

#include "synthetic_scan.h"

namespace lidarcast {
namespace {

SensorConfig Small() {
  SensorConfig s = *SensorPreset("hdl64e");
  s.height = 16;
  s.width = 128;
  return s;
}

TEST(RangeTensor, ProjectBatchEqualsPerCloudProjection) {
  const RangeProjector p = *RangeProjector::Create(Small());
  std::vector<PointCloud> clouds;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    testing::SyntheticScanOptions o;
    o.azimuth_steps = 300;
    o.seed = seed;
    clouds.push_back(testing::SyntheticScan(p.config(), o));
  }
  std::vector<const PointCloud*> ptrs;
  for (const PointCloud& c : clouds) ptrs.push_back(&c);
  absl::StatusOr<at::Tensor> t = ProjectBatch(p, ptrs, 2, 3, 2);
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->sizes(), (std::vector<int64_t>{2, 3, 16, 128}));
  for (int i = 0; i < 6; ++i) {
    const RangeImage image = p.Project(clouds[i]);
    const at::Tensor expected = at::from_blob(const_cast<float*>(image.range.data()), {16, 128});
    EXPECT_TRUE(at::equal((*t)[i / 3][i % 3], expected)) << i;
  }
  EXPECT_FALSE(ProjectBatch(p, ptrs, 2, 2).ok());
  ptrs[1] = nullptr;
  EXPECT_FALSE(ProjectBatch(p, ptrs, 2, 3).ok());
}

TEST(RangeTensor, ReprojectTensorMatchesReprojectAndIsDifferentiable) {
  const RangeProjector p = *RangeProjector::Create(Small());
  const at::Tensor dirs = PixelDirectionTensor(p, PixelAnchor::kCenter);
  ASSERT_EQ(dirs.sizes(), (std::vector<int64_t>{16, 128, 3}));
  at::Tensor range = at::rand({1, 2, 16, 128}) * 50 + 1;
  range.set_requires_grad(true);
  absl::StatusOr<at::Tensor> xyz = ReprojectTensor(range, dirs);
  ASSERT_TRUE(xyz.ok()) << xyz.status();
  EXPECT_EQ(xyz->sizes(), (std::vector<int64_t>{1, 2, 16, 128, 3}));
  const at::Tensor r0 = range.detach()[0][1].contiguous();
  const PointCloud cloud = p.Reproject(absl::MakeConstSpan(r0.data_ptr<float>(), 16 * 128));
  ASSERT_EQ(cloud.size(), 16u * 128u);
  const at::Tensor x = (*xyz)[0][1].reshape({-1, 3});
  for (int i : {0, 100, 2047}) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(x[i][k].item<float>(), cloud.points[i][k], 1e-4);
    }
  }
  xyz->norm(2, -1).sum().backward();
  // |range * unit ray| = range, so d/d range of the summed norms is 1 everywhere.
  EXPECT_TRUE(at::allclose(range.grad(), at::ones_like(range), 1e-5, 1e-5));
  EXPECT_FALSE(ReprojectTensor(at::zeros({4, 5}), dirs).ok());
}

TEST(RangeTensor, TensorToCloudsAppliesMaskPerFrame) {
  const RangeProjector p = *RangeProjector::Create(Small());
  at::Tensor range = at::full({2, 1, 16, 128}, 10.0f);
  range[1][0][3][4] = -1.0f;
  at::Tensor mask = at::zeros_like(range);
  mask[0][0][0][0] = 0.7f;
  mask[1][0].fill_(0.9f);
  absl::StatusOr<std::vector<PointCloud>> clouds = TensorToClouds(p, range, mask);
  ASSERT_TRUE(clouds.ok()) << clouds.status();
  ASSERT_EQ(clouds->size(), 2u);
  EXPECT_EQ((*clouds)[0].size(), 1u);
  EXPECT_EQ((*clouds)[1].size(), 16u * 128u - 1u);
  EXPECT_EQ((*TensorToClouds(p, range, at::Tensor()))[0].size(), 16u * 128u);
  EXPECT_FALSE(TensorToClouds(p, at::zeros({2, 16, 64}), at::Tensor()).ok());
  EXPECT_FALSE(TensorToClouds(p, range, at::zeros({2, 16, 128})).ok());
}

}  // namespace
}  // namespace lidarcast
