#include "lidarcast/drive/transform_buffer.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace lidarcast {
namespace {

Pose Make(double yaw, Eigen::Vector3d t) {
  Pose p = Pose::Identity();
  p.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  p.translation() = t;
  return p;
}

TEST(TransformBufferTest, AChainOfAMovingAndAStaticLinkIsInterpolated) {
  TransformBuffer tf;
  const Pose mount = Make(0.1, {1.0, 0.0, 1.8});
  ASSERT_TRUE(tf.Add("base_link", "velodyne", 0, mount, true).ok());
  ASSERT_TRUE(tf.Add("odom", "base_link", 2'000'000, Make(0.2, {10, 0, 0}), false).ok());
  ASSERT_TRUE(tf.Add("odom", "base_link", 1'000'000, Make(0.0, {0, 0, 0}), false).ok());
  absl::StatusOr<Pose> mid = tf.Lookup("odom", "velodyne", 1'500'000);
  ASSERT_TRUE(mid.ok()) << mid.status();
  const Pose want = Make(0.1, {5, 0, 0}) * mount;
  EXPECT_TRUE(mid->isApprox(want, 1e-12)) << mid->matrix() << "\n" << want.matrix();
  // Both frames below the root: odom's pose in velodyne's frame is the inverse.
  absl::StatusOr<Pose> inverse = tf.Lookup("velodyne", "odom", 1'500'000);
  ASSERT_TRUE(inverse.ok());
  EXPECT_TRUE(inverse->isApprox(want.inverse(), 1e-12));
  EXPECT_EQ(tf.Root("velodyne"), "odom");
  // Within the tolerance past the last sample, the last one; beyond it, refused.
  EXPECT_TRUE(tf.Lookup("odom", "velodyne", 2'050'000).ok());
  const absl::StatusOr<Pose> late = tf.Lookup("odom", "velodyne", 3'000'000);
  ASSERT_FALSE(late.ok());
  EXPECT_NE(late.status().message().find("known from 1 to 2 s"), std::string::npos)
      << late.status();
}

TEST(TransformBufferTest, UnconnectedFramesAndTwoParentsAreRefused) {
  TransformBuffer tf;
  ASSERT_TRUE(tf.Add("odom", "base_link", 0, Pose::Identity(), false).ok());
  ASSERT_TRUE(tf.Add("map", "gps", 0, Pose::Identity(), false).ok());
  const absl::StatusOr<Pose> apart = tf.Lookup("map", "base_link", 0);
  ASSERT_FALSE(apart.ok());
  EXPECT_NE(apart.status().message().find("not connected"), std::string::npos);
  EXPECT_FALSE(tf.Add("map", "base_link", 0, Pose::Identity(), false).ok());
  EXPECT_FALSE(tf.Add("a", "a", 0, Pose::Identity(), false).ok());
  // A loop is refused, not followed for ever.
  ASSERT_TRUE(tf.Add("base_link", "odom2", 0, Pose::Identity(), false).ok());
  ASSERT_TRUE(tf.Add("odom2", "x", 0, Pose::Identity(), false).ok());
  TransformBuffer loop;
  ASSERT_TRUE(loop.Add("a", "b", 0, Pose::Identity(), true).ok());
  ASSERT_TRUE(loop.Add("b", "a", 0, Pose::Identity(), true).ok());
  EXPECT_FALSE(loop.Lookup("a", "b", 0).ok());
}

}  // namespace
}  // namespace lidarcast
