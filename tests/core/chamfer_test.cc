#include "lidarcast/geometry/chamfer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "lidarcast/geometry/nearest_point_tree.h"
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

double BruteNearest(const Points& cloud, const Eigen::Vector3f& q) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& p : cloud)
    best = std::min(best, (p.cast<double>() - q.cast<double>()).squaredNorm());
  return best;
}

// Clouds of every size around the leaf size, with duplicates, a plane, far points and one on top
// of another: every answer is the exact nearest distance.
TEST(NearestPointTree, NearestAndNearestAllAreExact) {
  for (int n : {1, 2, 7, 31, 32, 33, 65, 500, 3000}) {
    Points cloud = RandomCloud(n, 20 + n, 5.0f);
    for (int i = 0; i < n / 5; ++i) cloud.push_back(cloud[i]);                  // duplicates
    for (int i = 0; i < n / 7; ++i) cloud.emplace_back(i * 0.01f, 0.0f, 0.0f);  // a line
    if (n > 3) cloud.emplace_back(1e6f, -1e6f, 3.0f);
    const NearestPointTree tree(cloud);
    ASSERT_EQ(tree.size(), cloud.size());
    Points queries = RandomCloud(400, 30 + n, 7.0f);
    queries.insert(queries.end(), cloud.begin(), cloud.begin() + std::min<size_t>(50, n));
    queries.emplace_back(-1e7f, 5.0f, 5.0f);
    for (const Eigen::Vector3f& q : queries) {
      const Neighbor nn = tree.Nearest(q);
      ASSERT_GE(nn.index, 0);
      ASSERT_LT(nn.index, static_cast<int>(cloud.size()));
      const double exact = BruteNearest(cloud, q);
      EXPECT_EQ((cloud[nn.index].cast<double>() - q.cast<double>()).squaredNorm(), exact);
      EXPECT_EQ(nn.squared_distance, exact);
    }
    const NearestPointTree query_tree(queries);
    for (int threads : {1, 2, 3}) {
      const std::vector<int32_t> all = tree.NearestAll(query_tree, threads);
      ASSERT_EQ(all.size(), queries.size());
      for (size_t i = 0; i < queries.size(); ++i) {
        EXPECT_EQ((cloud[all[i]].cast<double>() - queries[i].cast<double>()).squaredNorm(),
                  BruteNearest(cloud, queries[i]))
            << "n " << n << " query " << i;
      }
    }
  }
}

TEST(NearestPointTree, EmptyAndNonFinite) {
  const NearestPointTree empty(Points{});
  EXPECT_EQ(empty.Nearest({0, 0, 0}).index, -1);
  EXPECT_TRUE(empty.NearestAll(NearestPointTree(RandomCloud(10, 1, 1.0f))).empty());
  EXPECT_EQ(NearestPointTree(RandomCloud(10, 1, 1.0f)).NearestAll(empty).size(), 0u);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  // Points that are not finite are never nearer than finite ones; a query that is not finite
  // still gets an index.
  const Points cloud = {{nan, 0, 0}, {1, 2, 3}, {inf, -inf, 0}, {4, 5, 6}};
  const NearestPointTree tree(cloud);
  EXPECT_EQ(tree.Nearest({1.1f, 2, 3}).index, 1);
  EXPECT_EQ(tree.Nearest({3.9f, 5, 6}).index, 3);
  const int32_t any = tree.Nearest({nan, 0, 0}).index;
  EXPECT_GE(any, 0);
  EXPECT_LT(any, 4);
}

// The evaluation's shared path: clouds on one pixel grid that share points give, each, exactly
// what ChamferDistance gives.
TEST(ChamferDistances, EqualsChamferDistanceBitForBit) {
  const int pixels = 4000;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<float> u(-20.0f, 20.0f);
  std::bernoulli_distribution keep(0.8), share(0.6);
  // Three "methods": per pixel a point or none; the second and third often take the first's.
  std::vector<Points> clouds(3);
  std::vector<std::vector<int32_t>> cells(3);
  for (int px = 0; px < pixels; ++px) {
    const Eigen::Vector3f own(u(rng), u(rng), u(rng) * 0.1f);
    for (int m = 0; m < 3; ++m) {
      if (!keep(rng)) continue;
      const bool shared = m > 0 && share(rng) && !cells[0].empty() && cells[0].back() == px;
      clouds[m].push_back(shared ? clouds[0].back() : Eigen::Vector3f(u(rng), u(rng), 0.5f));
      if (m == 0) clouds[m].back() = own;
      cells[m].push_back(px);
    }
  }
  const ChamferTarget truth(RandomCloud(3500, 8, 20.0f));
  std::vector<ChamferTarget> targets;
  for (const Points& c : clouds) targets.emplace_back(c);
  const ChamferTarget empty(Points{});
  const std::vector<int32_t> wrong_size(3, 0);
  std::vector<int32_t> descending = cells[1];
  std::reverse(descending.begin(), descending.end());
  std::vector<PredictionWithCells> in = {{&targets[0], &cells[0]},   {&targets[1], &cells[1]},
                                         {&empty, nullptr},          {&targets[2], &cells[2]},
                                         {&targets[2], nullptr},     {&targets[1], &wrong_size},
                                         {&targets[1], &descending}, {nullptr, nullptr}};
  for (int threads : {1, 2}) {
    const std::vector<absl::StatusOr<ChamferResult>> out = ChamferDistances(in, truth, {threads});
    ASSERT_EQ(out.size(), in.size());
    for (size_t k : {0, 1, 3, 4}) {
      ASSERT_TRUE(out[k].ok()) << k << ": " << out[k].status();
      const ChamferResult alone = *ChamferDistance(*in[k].target, truth, {threads});
      EXPECT_EQ(out[k]->distance, alone.distance) << k;
      EXPECT_EQ(out[k]->pred_to_gt, alone.pred_to_gt) << k;
      EXPECT_EQ(out[k]->gt_to_pred, alone.gt_to_pred) << k;
      EXPECT_EQ(out[k]->pred_points, alone.pred_points);
      EXPECT_EQ(out[k]->gt_points, 3500);
      EXPECT_NEAR(out[k]->distance,
                  BruteForceChamferDistance(in[k].target->points(), truth.points())->distance,
                  1e-9 * alone.distance);
    }
    for (size_t k : {2, 5, 6, 7}) {
      EXPECT_EQ(out[k].status().code(), absl::StatusCode::kInvalidArgument) << k;
    }
  }
  EXPECT_TRUE(ChamferDistances({}, truth).empty());
  const std::vector<absl::StatusOr<ChamferResult>> none =
      ChamferDistances({{&targets[0], &cells[0]}}, empty);
  EXPECT_FALSE(none[0].ok());
}

}  // namespace
}  // namespace lidarcast
