#include "lidarcast/geometry/chamfer.h"

#include <gtest/gtest.h>

#include <random>

#include "lidarcast/geometry/point_kd_tree.h"
#include "lidarcast/io/kitti_io.h"
#include "test_paths.h"

namespace lidarcast {
namespace {

using Points = std::vector<Eigen::Vector3f>;

Points RandomCloud(int n, uint64_t seed, float extent) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-extent, extent);
  Points p;
  for (int i = 0; i < n; ++i) p.emplace_back(u(rng), u(rng), u(rng) * 0.1f);
  return p;
}

TEST(Chamfer, HandComputedExample) {
  const Points a = {{0, 0, 0}, {2, 0, 0}};
  const Points b = {{0, 1, 0}};
  // a -> b: (1 + 5) / 2 = 3; b -> a: 1.
  absl::StatusOr<ChamferResult> r = ChamferDistance(a, b);
  ASSERT_TRUE(r.ok());
  EXPECT_DOUBLE_EQ(r->pred_to_gt, 3.0);
  EXPECT_DOUBLE_EQ(r->gt_to_pred, 1.0);
  EXPECT_DOUBLE_EQ(r->distance, 4.0);
  EXPECT_EQ(r->pred_points, 2);
  EXPECT_EQ(r->gt_points, 1);
}

TEST(Chamfer, IdenticalCloudsAreZero) {
  const Points a = RandomCloud(5000, 1, 30.0f);
  EXPECT_EQ(ChamferDistance(a, a)->distance, 0.0);
}

TEST(Chamfer, EqualsBruteForce) {
  for (uint64_t seed : {2u, 3u, 4u}) {
    const Points a = RandomCloud(3000 + 500 * seed, seed, 40.0f);
    const Points b = RandomCloud(4000, seed + 100, 40.0f);
    const ChamferResult fast = *ChamferDistance(a, b, {2});
    const ChamferResult brute = *BruteForceChamferDistance(a, b, {1});
    EXPECT_NEAR(fast.distance, brute.distance, 1e-6 * brute.distance);
    EXPECT_NEAR(fast.pred_to_gt, brute.pred_to_gt, 1e-6 * brute.pred_to_gt);
    EXPECT_NEAR(fast.gt_to_pred, brute.gt_to_pred, 1e-6 * brute.gt_to_pred);
  }
}

TEST(Chamfer, EqualsBruteForceOnRealFrames) {
  const std::filesystem::path dir = testing::RealKittiFramesDir();
  if (dir.empty()) GTEST_SKIP() << "../shared/data/kitti_object_velodyne is not here";
  const Points a = SamplePoints(ReadKittiScan(dir / "000000.bin")->points, 4000, 1);
  const Points b = SamplePoints(ReadKittiScan(dir / "000001.bin")->points, 4000, 2);
  const double fast = ChamferDistance(a, b)->distance;
  const double brute = BruteForceChamferDistance(a, b)->distance;
  EXPECT_NEAR(fast, brute, 1e-6 * brute);
}

TEST(Chamfer, ThreadCountDoesNotChangeTheResult) {
  const Points a = RandomCloud(20000, 5, 40.0f);
  const Points b = RandomCloud(20000, 6, 40.0f);
  EXPECT_NEAR(ChamferDistance(a, b, {1})->distance, ChamferDistance(a, b, {4})->distance, 1e-12);
}

TEST(Chamfer, EmptyCloudIsAnError) {
  const Points a = RandomCloud(10, 1, 1.0f);
  EXPECT_EQ(ChamferDistance(a, {}).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(BruteForceChamferDistance({}, a).ok());
  EXPECT_FALSE(SampledChamferDistance(a, a, 0, 1).ok());
}

TEST(Chamfer, SamplingIsSeededAndWithoutReplacement) {
  const Points a = RandomCloud(1000, 7, 10.0f);
  const Points s1 = SamplePoints(a, 100, 42);
  const Points s2 = SamplePoints(a, 100, 42);
  const Points s3 = SamplePoints(a, 100, 43);
  ASSERT_EQ(s1.size(), 100u);
  EXPECT_EQ(s1, s2);
  EXPECT_NE(s1, s3);
  PointKdTree tree(a);
  for (const Eigen::Vector3f& p : s1) EXPECT_EQ(tree.Nearest(p).squared_distance, 0.0);
  std::vector<Eigen::Vector3f> sorted = s1;
  auto less = [](const Eigen::Vector3f& x, const Eigen::Vector3f& y) {
    return std::lexicographical_compare(x.data(), x.data() + 3, y.data(), y.data() + 3);
  };
  std::sort(sorted.begin(), sorted.end(), less);
  EXPECT_EQ(std::adjacent_find(sorted.begin(), sorted.end()), sorted.end());
  EXPECT_EQ(SamplePoints(a, 5000, 1).size(), 1000u);
}

TEST(Chamfer, SampledVariantIsDeterministic) {
  const Points a = RandomCloud(50000, 8, 40.0f);
  const Points b = RandomCloud(50000, 9, 40.0f);
  const double d1 = SampledChamferDistance(a, b, 32768, 1)->distance;
  EXPECT_EQ(d1, SampledChamferDistance(a, b, 32768, 1)->distance);
  EXPECT_GT(d1, ChamferDistance(a, b)->distance);  // sparser clouds are further apart
}

TEST(PointKdTree, NearestIsExact) {
  const Points a = RandomCloud(2000, 10, 5.0f);
  PointKdTree tree(a);
  const Points queries = RandomCloud(200, 11, 6.0f);
  const std::vector<Neighbor> all = tree.NearestAll(queries, 2);
  for (size_t q = 0; q < queries.size(); ++q) {
    double best = 1e30;
    for (const auto& p : a) best = std::min(best, (p - queries[q]).cast<double>().squaredNorm());
    EXPECT_NEAR(all[q].squared_distance, best, 1e-9 * (1 + best));
  }
  PointKdTree empty(Points{});
  EXPECT_EQ(empty.Nearest({0, 0, 0}).index, -1);
}

TEST(ChamferTarget, ReusedTreeGivesTheSameDistance) {
  std::vector<Eigen::Vector3f> a, b;
  for (int i = 0; i < 500; ++i) {
    a.emplace_back(std::sin(i * 0.37f) * 10, std::cos(i * 0.11f) * 5, i * 0.01f);
    b.emplace_back(std::sin(i * 0.23f) * 9, std::cos(i * 0.19f) * 6, i * 0.012f);
  }
  const ChamferTarget target(b);
  for (int round = 0; round < 2; ++round) {
    const ChamferResult direct = *ChamferDistance(a, b);
    const ChamferResult reused = *ChamferDistance(a, target);
    EXPECT_DOUBLE_EQ(direct.distance, reused.distance);
    EXPECT_DOUBLE_EQ(direct.pred_to_gt, reused.pred_to_gt);
    EXPECT_EQ(reused.gt_points, 500);
    const ChamferResult both = *ChamferDistance(ChamferTarget(a), target);
    EXPECT_DOUBLE_EQ(both.distance, direct.distance);
  }
  ChamferTarget moved = ChamferTarget(a);
  EXPECT_NEAR(ChamferDistance(a, moved)->distance, 0.0, 1e-12);
  EXPECT_FALSE(ChamferDistance({}, target).ok());
}

}  // namespace
}  // namespace lidarcast
