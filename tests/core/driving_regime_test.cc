#include "lidarcast/geometry/driving_regime.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace lidarcast {
namespace {

// n motions of `step_m` forward and `yaw` left each.
std::vector<Pose> Motions(const std::vector<double>& steps_m, double yaw = 0.0) {
  std::vector<Pose> motions;
  for (double step : steps_m) {
    Pose m = Pose::Identity();
    m.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    m.translation() = Eigen::Vector3d(step, 0, 0);
    motions.push_back(m);
  }
  return motions;
}

TEST(DrivingRegime, SpeedClasses) {
  EXPECT_EQ(ClassifyDrivingRegime(Motions(std::vector<double>(9, 0.0)), 0.1).speed,
            SpeedRegime::kStanding);
  EXPECT_EQ(ClassifyDrivingRegime(Motions(std::vector<double>(9, 0.04)), 0.1).speed,
            SpeedRegime::kStanding);  // 0.4 m/s
  EXPECT_EQ(ClassifyDrivingRegime(Motions(std::vector<double>(9, 0.06)), 0.1).speed,
            SpeedRegime::kSlow);
  EXPECT_EQ(ClassifyDrivingRegime(Motions(std::vector<double>(9, 0.29)), 0.1).speed,
            SpeedRegime::kSlow);
  const DrivingRegime cruising = ClassifyDrivingRegime(Motions(std::vector<double>(9, 1.2)), 0.1);
  EXPECT_EQ(cruising.speed, SpeedRegime::kCruising);
  EXPECT_NEAR(cruising.speed_mps, 12.0, 1e-9);
  EXPECT_EQ(cruising.change, SpeedChange::kSteady);
  EXPECT_FALSE(cruising.turning);
  EXPECT_EQ(cruising.Labels(), (std::vector<std::string>{"cruising", "steady", "straight"}));
  // The period counts: the same steps at 20 Hz are twice as fast.
  EXPECT_EQ(ClassifyDrivingRegime(Motions(std::vector<double>(9, 0.2)), 0.05).speed,
            SpeedRegime::kCruising);
  EXPECT_EQ(ClassifyDrivingRegime({}, 0.1).speed, SpeedRegime::kStanding);
}

TEST(DrivingRegime, BrakingAndAccelerating) {
  // From 8 m/s down by 2 m/s^2: 0.8, 0.78, ... m per frame.
  std::vector<double> braking, accelerating;
  for (int i = 0; i < 9; ++i) {
    braking.push_back(0.8 - 0.02 * i);
    accelerating.push_back(0.1 + 0.02 * i);
  }
  const DrivingRegime b = ClassifyDrivingRegime(Motions(braking), 0.1);
  EXPECT_EQ(b.change, SpeedChange::kBraking);
  EXPECT_NEAR(b.acceleration_mps2, -2.0, 1e-9);
  EXPECT_EQ(ClassifyDrivingRegime(Motions(accelerating), 0.1).change, SpeedChange::kAccelerating);
  std::vector<double> gentle;
  for (int i = 0; i < 9; ++i) gentle.push_back(0.8 - 0.005 * i);  // -0.5 m/s^2
  EXPECT_EQ(ClassifyDrivingRegime(Motions(gentle), 0.1).change, SpeedChange::kSteady);
}

TEST(DrivingRegime, TurningIsTheNetHeadingChange) {
  const DrivingRegime turn = ClassifyDrivingRegime(Motions(std::vector<double>(9, 0.5), 0.03), 0.1);
  EXPECT_TRUE(turn.turning);  // 0.3 rad/s
  EXPECT_NEAR(turn.yaw_rate_rad_s, 0.3, 1e-9);
  EXPECT_EQ(turn.Labels()[2], "turning");
  EXPECT_FALSE(
      ClassifyDrivingRegime(Motions(std::vector<double>(9, 0.5), 0.005), 0.1).turning);  // 0.05
  // Right turns count as turns; a wiggle left and right does not.
  EXPECT_TRUE(ClassifyDrivingRegime(Motions(std::vector<double>(9, 0.5), -0.03), 0.1).turning);
  std::vector<Pose> wiggle = Motions(std::vector<double>(4, 0.5), 0.05);
  for (const Pose& m : Motions(std::vector<double>(4, 0.5), -0.05)) wiggle.push_back(m);
  EXPECT_FALSE(ClassifyDrivingRegime(wiggle, 0.1).turning);
}

TEST(DrivingRegime, EveryLabelIsListed) {
  const std::vector<std::string> all = DrivingRegimeLabels();
  EXPECT_EQ(all.size(), 8u);
  for (double step : {0.0, 0.1, 1.0}) {
    for (double yaw : {0.0, 0.05}) {
      for (const std::string& l : ClassifyDrivingRegime(Motions({step, step}, yaw), 0.1).Labels()) {
        EXPECT_NE(std::find(all.begin(), all.end(), l), all.end()) << l;
      }
    }
  }
}

}  // namespace
}  // namespace lidarcast
