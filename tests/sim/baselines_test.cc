#include "lidarcast/predict/baselines.h"

#include <gtest/gtest.h>

#include "lidarcast/geometry/chamfer.h"
#include "lidarcast/io/kitti_sequence.h"
#include "lidarcast/predict/window_motion.h"
#include "lidarcast/sim/sequence_simulation.h"
#include "test_paths.h"

namespace lidarcast {
namespace {

// A drive through the static town (only the ego vehicle moves), P + F = 10 frames.
class BaselinesTest : public testing::TempDirTest {
 protected:
  void SetUp() override {
    TempDirTest::SetUp();
    sim::SimulationConfig c;
    c.town = *sim::TownPreset("static");
    c.sensor = *SensorPreset("hdl64e");
    c.lidar = sim::DefaultLidarModel(c.sensor);
    c.frames = 10;
    c.seed = 21;
    c.warmup_s = 4.0;
    ASSERT_TRUE(sim::SimulateSequence(c, dir() / "sequences" / "00").ok());
    seq_ = std::make_unique<KittiSequence>(*KittiSequence::Open(dir(), "00"));
    projector_ = std::make_unique<RangeProjector>(*RangeProjector::Create(c.sensor));
    for (int f = 0; f < 10; ++f) {
      scans_.push_back(*seq_->Scan(f));
      ranges_.push_back(projector_->Project(scans_.back(), {false}).range);
    }
  }
  PredictorInput Window(bool with_poses) const {
    PredictorInput in;
    in.past_ranges.assign(ranges_.begin(), ranges_.begin() + 5);
    if (with_poses) in.past_poses.assign(seq_->poses().begin(), seq_->poses().begin() + 5);
    return in;
  }
  double Chamfer(const std::vector<float>& predicted, int frame) const {
    return ChamferDistance(projector_->Reproject(predicted).points,
                           projector_->Reproject(ranges_[frame]).points)
        ->distance;
  }
  std::unique_ptr<KittiSequence> seq_;
  std::unique_ptr<RangeProjector> projector_;
  std::vector<PointCloud> scans_;
  std::vector<std::vector<float>> ranges_;
};

TEST_F(BaselinesTest, IcpRecoversTheTrueMotion) {
  const Pose truth = RelativeMotion(seq_->poses()[3], seq_->poses()[4]);
  ASSERT_GT(truth.translation().norm(), 0.3);
  absl::StatusOr<IcpResult> icp = EstimateMotionIcp(scans_[4], scans_[3]);
  ASSERT_TRUE(icp.ok()) << icp.status();
  EXPECT_LT((icp->motion.translation() - truth.translation()).norm(), 0.05);
  const double angle = Eigen::AngleAxisd(icp->motion.linear().transpose() * truth.linear()).angle();
  EXPECT_LT(angle, 0.2 * M_PI / 180.0);
}

// A server fills a lost scan with an empty one when it has nothing better: ICP then looks past
// it, and the motion per frame is the one between the scans around it, shared evenly.
TEST_F(BaselinesTest, AnEmptyScanBeforeTheNewestIsSkippedByIcp) {
  PredictorInput in = Window(false);
  std::vector<PointCloud> clouds;
  for (const auto& r : in.past_ranges) clouds.push_back(projector_->Reproject(r));
  const WindowMotion whole = *EstimateWindowMotion(in, clouds, {});
  in.past_ranges[3].assign(in.past_ranges[3].size(), -1.0f);
  clouds[3] = PointCloud();
  absl::StatusOr<WindowMotion> gap = EstimateWindowMotion(in, clouds, {});
  ASSERT_TRUE(gap.ok()) << gap.status();
  EXPECT_LT((gap->last_motion.translation() - whole.last_motion.translation()).norm(), 0.05);
  const Pose two = gap->last_motion * gap->last_motion;
  const Pose truth = RelativeMotion(seq_->poses()[2], seq_->poses()[4]);
  EXPECT_LT((two.translation() - truth.translation()).norm(), 0.1);
  for (BaselineKind kind : {BaselineKind::kConstantVelocity, BaselineKind::kRayTracing}) {
    EXPECT_TRUE(BaselinePredictor(kind, *projector_, 5).Predict(in).ok());
  }
}

TEST_F(BaselinesTest, MovingBaselinesBeatIdentityOnAMovingSensor) {
  for (bool with_poses : {true, false}) {
    const BaselinePredictor identity(BaselineKind::kIdentity, *projector_, 5);
    const BaselinePredictor cv(BaselineKind::kConstantVelocity, *projector_, 5);
    const BaselinePredictor rt(BaselineKind::kRayTracing, *projector_, 5);
    const PredictorOutput a = *identity.Predict(Window(with_poses));
    const PredictorOutput b = *cv.Predict(Window(with_poses));
    const PredictorOutput c = *rt.Predict(Window(with_poses));
    ASSERT_EQ(a.ranges.size(), 5u);
    EXPECT_EQ(a.ranges[2], ranges_[4]);  // identity repeats the last scan
    const double id3 = Chamfer(a.ranges[2], 7), cv3 = Chamfer(b.ranges[2], 7),
                 rt3 = Chamfer(c.ranges[2], 7);
    std::printf("step 3 (%s): identity %.3f, constant velocity %.3f, ray tracing %.3f m^2\n",
                with_poses ? "poses" : "ICP", id3, cv3, rt3);
    // Ray tracing from the last two scans; with all five, the older viewpoints' points on the
    // far sides of trees, poles and cars win pixels the new viewpoint sees something else in
    // (measured: 1.36 m^2 with five, 0.70 with two, on this drive).
    PredictorInput two = Window(with_poses);
    two.past_ranges.erase(two.past_ranges.begin(), two.past_ranges.begin() + 3);
    if (with_poses) two.past_poses.erase(two.past_poses.begin(), two.past_poses.begin() + 3);
    const double rt2 = Chamfer(rt.Predict(two)->ranges[2], 7);
    EXPECT_LT(cv3, 0.75 * id3);
    EXPECT_LT(rt2, 0.75 * id3);
    EXPECT_LT(rt3, 1.5 * id3);
    // Ray tracing renders more points than one moved scan.
    EXPECT_GT(std::count_if(c.ranges[0].begin(), c.ranges[0].end(), [](float r) { return r > 0; }),
              std::count_if(b.ranges[0].begin(), b.ranges[0].end(), [](float r) { return r > 0; }));
  }
}

TEST_F(BaselinesTest, RejectsMalformedWindows) {
  const BaselinePredictor cv(BaselineKind::kConstantVelocity, *projector_, 5);
  PredictorInput in = Window(true);
  in.past_poses.pop_back();
  EXPECT_FALSE(cv.Predict(in).ok());
  in = Window(false);
  in.past_ranges[1].resize(10);
  EXPECT_FALSE(cv.Predict(in).ok());
  in = Window(false);
  in.past_ranges.resize(1);
  EXPECT_FALSE(cv.Predict(in).ok());
}

}  // namespace
}  // namespace lidarcast
