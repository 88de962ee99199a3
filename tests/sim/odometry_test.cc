// The session odometry on simulated drives with true poses.
#include <gtest/gtest.h>

#include "lidarcast/geometry/ego_motion.h"
#include "lidarcast/geometry/odometry_error.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/geometry/scan_odometry.h"
#include "lidarcast/io/kitti_sequence.h"
#include "lidarcast/predict/window_motion.h"
#include "lidarcast/sim/sequence_simulation.h"
#include "test_paths.h"

namespace lidarcast {
namespace {

class OdometryTest : public testing::TempDirTest {
 protected:
  // A town drive with traffic, 64 x 1024, its scans as the predictor sees them (re-projected).
  void Simulate(const std::string& preset, int frames, uint64_t seed) {
    sim::SimulationConfig c;
    c.town = *sim::TownPreset(preset);
    c.sensor = *SensorPreset("hdl64e");
    c.sensor.width = 1024;
    c.lidar = sim::DefaultLidarModel(c.sensor);
    c.frames = frames;
    c.seed = seed;
    c.warmup_s = 4.0;
    const auto dir = this->dir() / preset;
    ASSERT_TRUE(sim::SimulateSequence(c, dir).ok());
    const KittiSequence seq = *KittiSequence::Open(dir);
    const RangeProjector projector = *RangeProjector::Create(c.sensor);
    clouds_.clear();
    for (int f = 0; f < frames; ++f) {
      clouds_.push_back(projector.Reproject(projector.Project(*seq.Scan(f), {false}).range));
    }
    truth_ = seq.lidar_poses();
  }
  std::vector<PointCloud> clouds_;
  std::vector<Pose> truth_;
};

TEST_F(OdometryTest, FollowsTheTruePosesCloserThanTheNewestPair) {
  Simulate("town", 20, 3);
  const std::vector<Pose> poses = OdometryPoses(clouds_);
  ASSERT_EQ(poses.size(), clouds_.size());
  EXPECT_TRUE(poses[0].isApprox(Pose::Identity()));
  const OdometryError e = CompareOdometry(truth_, poses, {5, 10});
  ASSERT_GT(e.segments, 0);
  EXPECT_LT(e.frame_translation_m, 0.05);
  EXPECT_LT(e.frame_rotation_deg, 0.2);
  EXPECT_LT(e.translation_percent, 2.0);
  std::vector<Pose> pair = {Pose::Identity()};
  for (size_t f = 1; f < clouds_.size(); ++f)
    pair.push_back(pair.back() * EstimateMotionIcp(clouds_[f], clouds_[f - 1])->motion);
  const OdometryError p = CompareOdometry(truth_, pair, {5, 10});
  EXPECT_LE(e.translation_percent, p.translation_percent * 1.1);
}

TEST_F(OdometryTest, LostScansTakeTheConstantMotionAndResetStartsOver) {
  Simulate("town", 8, 4);
  ScanOdometry odometry;
  for (int f = 0; f < 4; ++f) ASSERT_TRUE(odometry.Register(clouds_[f]).registered);
  const Pose before = odometry.pose();
  const Pose motion = odometry.last_motion();
  const size_t voxels = odometry.map().voxels();
  const OdometryStep lost = odometry.Register(PointCloud{});
  EXPECT_FALSE(lost.registered);
  EXPECT_TRUE(lost.pose.isApprox(before * motion));
  EXPECT_EQ(odometry.map().voxels(), voxels);
  // The next real scan is found again (frame 5, one frame after the lost one).
  const OdometryStep found = odometry.Register(clouds_[5]);
  ASSERT_TRUE(found.registered);
  const Pose truth = truth_[0].inverse() * truth_[5];
  EXPECT_LT((found.pose.translation() - truth.translation()).norm(), 0.1);
  odometry.Reset();
  EXPECT_EQ(odometry.frames(), 0);
  EXPECT_TRUE(odometry.Register(clouds_[6]).pose.isApprox(Pose::Identity()));
}

TEST_F(OdometryTest, ScansThatNeverConvergeInARowLoseTrack) {
  Simulate("town", 6, 6);
  OdometryOptions options;
  options.max_iterations = 1;  // no registration converges in one step
  options.max_unconverged_scans = 2;
  ScanOdometry odometry(options);
  EXPECT_FALSE(odometry.Register(clouds_[0]).restarted);  // the first scan needs no registration
  const OdometryStep once = odometry.Register(clouds_[1]);
  EXPECT_FALSE(once.converged);
  EXPECT_FALSE(once.restarted);
  const OdometryStep twice = odometry.Register(clouds_[2]);
  EXPECT_TRUE(twice.restarted);
  EXPECT_TRUE(twice.pose.isApprox(Pose::Identity()));
  EXPECT_FALSE(odometry.Register(clouds_[3]).restarted);  // counted afresh after the restart
  // With enough iterations the same scans converge and never restart.
  ScanOdometry tracking;
  for (int f = 0; f < 6; ++f) {
    const OdometryStep step = tracking.Register(clouds_[f]);
    EXPECT_FALSE(step.restarted) << f;
    if (f > 0) {
      EXPECT_TRUE(step.converged) << f;
    }
  }
}

TEST_F(OdometryTest, ADriveThatTurnsRoundOrStopsDeadStartsFromTheLikelierMotion) {
  // Every other frame: a car at twice the speed, whose turn round is far off the guess.
  Simulate("town", 13, 7);
  const auto truth_of = [&](int f) { return truth_[0].inverse() * truth_[f]; };
  ScanOdometry odometry;
  for (int f = 0; f <= 12; f += 2) {
    const OdometryStep step = odometry.Register(clouds_[f]);
    ASSERT_FALSE(step.restarted) << f;
    EXPECT_EQ(step.start, OdometryStep::Start::kConstantVelocity) << f;
  }
  // Replayed backwards from here (a load test's drive played to and fro).
  const OdometryStep back = odometry.Register(clouds_[10]);
  EXPECT_FALSE(back.restarted);
  EXPECT_EQ(back.start, OdometryStep::Start::kReversed);
  EXPECT_TRUE(back.converged);
  EXPECT_LT((back.pose.translation() - truth_of(10).translation()).norm(), 0.1);
  const OdometryStep on = odometry.Register(clouds_[8]);  // the reversed motion goes on
  EXPECT_EQ(on.start, OdometryStep::Start::kConstantVelocity);
  EXPECT_LT((on.pose.translation() - truth_of(8).translation()).norm(), 0.1);
  // Stopping dead, the same place again: this short drive's threshold is wide enough for the
  // constant-velocity guess to find it too; where every drop in agreement counts, it starts
  // from standing still.
  const OdometryStep stopped = odometry.Register(clouds_[8]);
  EXPECT_LT((stopped.pose.translation() - truth_of(8).translation()).norm(), 0.1);
  OdometryOptions eager;
  eager.restart_guess_below = 1.0;
  ScanOdometry stopping(eager);
  for (int f = 0; f <= 12; f += 2) ASSERT_FALSE(stopping.Register(clouds_[f]).restarted) << f;
  const OdometryStep dead = stopping.Register(clouds_[12]);
  EXPECT_EQ(dead.start, OdometryStep::Start::kStanding);
  EXPECT_LT((dead.pose.translation() - truth_of(12).translation()).norm(), 0.1);
}

TEST_F(OdometryTest, AWindowWithoutPosesIsPlacedByItsOwnOdometry) {
  Simulate("town", 6, 5);
  PredictorInput in;
  in.past_ranges.resize(5);
  const std::vector<PointCloud> window(clouds_.begin(), clouds_.begin() + 5);
  const WindowMotion m = *EstimateWindowMotion(in, window, {});
  const std::vector<Pose> poses = OdometryPoses(window);
  EXPECT_TRUE(m.last_motion.isApprox(poses[3].inverse() * poses[4]));
  for (int j = 0; j < 5; ++j) {
    const Pose truth = truth_[4].inverse() * truth_[j];
    EXPECT_LT((m.past_in_last[j].translation() - truth.translation()).norm(), 0.1) << j;
  }
  // A window of empty scans stands still.
  const WindowMotion still = *EstimateWindowMotion(in, std::vector<PointCloud>(5), {});
  for (const Pose& p : still.past_in_last) EXPECT_TRUE(p.isApprox(Pose::Identity()));
}

TEST(OdometryOptions, BadOptionsAreRefused) {
  EXPECT_TRUE(OdometryOptions{}.Validate().ok());
  OdometryOptions o;
  o.voxel_m = 0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.min_range_m = 200;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.max_iterations = 0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.max_unconverged_scans = -1;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.restart_guess_below = 1.5;
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace lidarcast
