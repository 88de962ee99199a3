#include "lidarcast/geometry/odometry_error.h"

#include <gtest/gtest.h>

#include <cmath>

#include "lidarcast/geometry/voxel_map.h"

namespace lidarcast {
namespace {

// A straight drive of 1 m per frame.
std::vector<Pose> Straight(int frames, double step_m = 1.0) {
  std::vector<Pose> poses;
  for (int f = 0; f < frames; ++f) {
    Pose p = Pose::Identity();
    p.translation() = Eigen::Vector3d(step_m * f, 0, 0);
    poses.push_back(p);
  }
  return poses;
}

TEST(OdometryError, ExactOdometryHasNoError) {
  const std::vector<Pose> truth = Straight(30);
  const OdometryError e = CompareOdometry(truth, truth, {5, 10});
  EXPECT_EQ(e.frames, 29);
  EXPECT_EQ(e.segments, (30 - 5) + (30 - 10));
  EXPECT_NEAR(e.translation_percent, 0.0, 1e-9);
  EXPECT_NEAR(e.rotation_deg_per_100m, 0.0, 1e-9);
  EXPECT_NEAR(e.frame_translation_m, 0.0, 1e-9);
}

TEST(OdometryError, AScaleErrorAndADrift) {
  const std::vector<Pose> truth = Straight(30);
  // 2% too short everywhere: 2% translation error, 0.02 m per frame.
  const OdometryError scale = CompareOdometry(truth, Straight(30, 0.98), {5, 10});
  EXPECT_NEAR(scale.translation_percent, 2.0, 1e-6);
  EXPECT_NEAR(scale.frame_translation_m, 0.02, 1e-9);
  // A yaw of 0.1 deg per frame on the estimate: 10 deg per 100 m.
  std::vector<Pose> turning = truth;
  Pose heading = Pose::Identity();
  for (size_t f = 1; f < turning.size(); ++f) {
    Pose step = Pose::Identity();
    step.translation() = Eigen::Vector3d(1, 0, 0);
    step.linear() =
        Eigen::AngleAxisd(0.1 * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    heading = heading * step;
    turning[f] = heading;
  }
  const OdometryError drift = CompareOdometry(truth, turning, {10});
  EXPECT_NEAR(drift.rotation_deg_per_100m, 10.0, 1e-6);
  EXPECT_NEAR(drift.frame_rotation_deg, 0.1, 1e-9);
  // World frames may differ: only relative motions count.
  std::vector<Pose> moved = truth;
  Pose offset = Pose::Identity();
  offset.translation() = Eigen::Vector3d(100, -3, 2);
  offset.linear() = Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  for (Pose& p : moved) p = offset * p;
  EXPECT_NEAR(CompareOdometry(truth, moved, {5}).translation_percent, 0.0, 1e-9);
}

TEST(OdometryError, ADriveShorterThanEveryLengthHasNoSegments) {
  const OdometryError e = CompareOdometry(Straight(5), Straight(5), {10});
  EXPECT_EQ(e.segments, 0);
  EXPECT_EQ(e.frames, 4);
  EXPECT_EQ(CompareOdometry({}, {}, {10}).frames, 0);
}

TEST(VoxelMap, NearestSearchesTheNeighbouringVoxelsOnly) {
  // 1 m voxels of at most 2 points, kept at least sqrt(1 / 2) m apart.
  VoxelMap map(1.0, 50.0, 2);
  map.Update({Eigen::Vector3f(0.1f, 0.5f, 0.5f), Eigen::Vector3f(0.3f, 0.5f, 0.5f),
              Eigen::Vector3f(0.9f, 0.5f, 0.5f), Eigen::Vector3f(0.95f, 0.1f, 0.1f),
              Eigen::Vector3f(3.5f, 0.5f, 0.5f)},
             Pose::Identity());
  EXPECT_EQ(map.points(), 3u);  // 0.3 too close to 0.1; 0.95 finds the voxel full
  EXPECT_EQ(map.voxels(), 2u);
  Eigen::Vector3d nearest;
  double sq = 0;
  ASSERT_TRUE(map.Nearest(Eigen::Vector3d(1.4, 0.5, 0.5), &nearest, &sq));
  EXPECT_NEAR(nearest.x(), 0.9, 1e-6);
  EXPECT_NEAR(sq, 0.5 * 0.5, 1e-6);
  // Two voxels away from both: nothing.
  EXPECT_FALSE(map.Nearest(Eigen::Vector3d(-1.5, 0.5, 0.5), &nearest, &sq));
  // Points seen from a moved sensor are placed in the world.
  Pose at = Pose::Identity();
  at.translation() = Eigen::Vector3d(10, 0, 0);
  map.Update({Eigen::Vector3f(0.5f, 0.5f, 0.5f)}, at);
  ASSERT_TRUE(map.Nearest(Eigen::Vector3d(10.5, 0.5, 0.5), &nearest, &sq));
  EXPECT_NEAR(sq, 0.0, 1e-9);
  // Voxels farther than 50 m from the newest pose are dropped.
  at.translation() = Eigen::Vector3d(56, 0, 0);
  map.Update({}, at);
  EXPECT_EQ(map.voxels(), 1u);
}

TEST(VoxelMap, ABoundedSearchFindsWhatTheFullSearchFindsWithinTheBound) {
  VoxelMap map(1.0, 100.0, 20);
  std::vector<Eigen::Vector3f> points;
  uint32_t state = 12345;
  const auto uniform = [&state] {  // in [-4, 4)
    state = state * 1664525u + 1013904223u;
    return static_cast<float>(state >> 8) / static_cast<float>(1 << 24) * 8.0f - 4.0f;
  };
  for (int i = 0; i < 3000; ++i) points.emplace_back(uniform(), uniform(), uniform());
  map.Update(points, Pose::Identity());
  for (int q = 0; q < 2000; ++q) {
    const Eigen::Vector3d query(uniform(), uniform(), uniform());
    Eigen::Vector3d full, bounded;
    double full_sq = 0, bounded_sq = 0;
    const bool any = map.Nearest(query, &full, &full_sq);
    for (const double bound : {0.05, 0.3, 0.8, 2.0}) {
      const bool found = map.Nearest(query, &bounded, &bounded_sq, nullptr, bound * bound);
      ASSERT_EQ(found, any && full_sq < bound * bound) << q << " " << bound;
      if (found) {
        EXPECT_EQ(bounded_sq, full_sq);
        EXPECT_TRUE(bounded == full);
      }
    }
  }
}

}  // namespace
}  // namespace lidarcast
