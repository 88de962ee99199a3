#include "lidarcast/client_tools/online_evaluation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "lidarcast/client_tools/evaluation_thread.h"
#include "lidarcast/io/wire_format.h"

namespace lidarcast::client {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

SensorConfig SmallSensor() {
  SensorConfig s;
  s.name = "small";
  s.height = 16;
  s.width = 128;
  return s;
}

// A wall all around the sensor, 10 m away, seen from `x` metres along x.
PointCloud Wall(double x) {
  PointCloud c;
  for (int a = 0; a < 360; a += 2) {
    for (int e = -24; e <= 2; e += 2) {
      const double az = a * M_PI / 180, el = e * M_PI / 180;
      c.points.emplace_back(10 * std::cos(el) * std::cos(az) - x, 10 * std::cos(el) * std::sin(az),
                            10 * std::sin(el));
    }
  }
  return c;
}

PointCloud Shifted(PointCloud c, float dx) {
  for (auto& p : c.points) p.x() += dx;
  return c;
}

class OnlineEvaluatorTest : public ::testing::Test {
 protected:
  OnlineEvaluatorTest() : projector_(*RangeProjector::Create(SmallSensor())) {
    for (int i = 0; i < 4; ++i) scans_.push_back(Wall(0.3 * i));
  }

  // The answer to scan `frame`: a prediction of `clouds`, one per step.
  StreamAnswer Answer(int frame, const std::vector<PointCloud>& clouds, int filled = 0) const {
    StreamAnswer a;
    a.sequence = frame;
    a.received = t0_ + std::chrono::milliseconds(30);
    v1::Prediction* p = a.response.mutable_prediction();
    p->set_predictor("net/2");
    p->set_filled_inputs(filled);
    p->set_period_us(100000);
    p->mutable_timings()->set_total_seconds(0.02);
    p->mutable_timings()->set_inference_seconds(0.01);
    for (const PointCloud& c : clouds) p->add_frames()->set_data(EncodePoints(c, false));
    return a;
  }

  PointCloud Truth(int frame) const { return GroundTruth(projector_, scans_[frame]); }

  const Clock::time_point t0_ = Clock::now();
  const v1::ModelInfo info_;
  const RangeProjector projector_;
  std::vector<PointCloud> scans_;
};

TEST_F(OnlineEvaluatorTest, APerfectPredictionScoresZeroAndAShiftedOneMore) {
  OnlineEvaluator online({}, info_, projector_, scans_);
  online.MarkSent(0, t0_);
  online.Evaluate(Answer(0, {Truth(1), Shifted(Truth(2), 1.0f)}));
  const OnlineResults r = online.Results();
  EXPECT_EQ(r.answered, 1);
  EXPECT_EQ(r.predictions, 1);
  EXPECT_EQ(online.predictions(), 1);
  EXPECT_EQ(r.answered_by, "net/2");
  ASSERT_EQ(r.chamfer_by_step.size(), 2u);
  EXPECT_EQ(r.chamfer_by_step.at(1), std::vector<double>{0.0});
  ASSERT_EQ(r.chamfer_by_step.at(2).size(), 1u);
  EXPECT_GT(r.chamfer_by_step.at(2)[0], 0.1);
  EXPECT_TRUE(r.chamfer_filled_by_step.empty());
  ASSERT_EQ(r.latency.size(), 1u);
  EXPECT_NEAR(r.latency[0], 0.03, 1e-6);
  EXPECT_EQ(r.server_total, std::vector<double>{0.02});
  EXPECT_EQ(r.inference, std::vector<double>{0.01});
  EXPECT_FALSE(r.write_failed);
}

TEST_F(OnlineEvaluatorTest, FilledWindowsScoreApartAndStepsPastTheDriveAreNotScored) {
  OnlineEvaluator online({}, info_, projector_, scans_);
  online.Evaluate(Answer(2, {Truth(3), Truth(3)}, /*filled=*/1));
  const OnlineResults r = online.Results();
  EXPECT_EQ(r.filled_predictions, 1);
  EXPECT_TRUE(r.chamfer_by_step.empty());
  ASSERT_EQ(r.chamfer_filled_by_step.size(), 1u);  // step 2 would be scan 4: none
  EXPECT_EQ(r.chamfer_filled_by_step.at(1), std::vector<double>{0.0});
}

TEST_F(OnlineEvaluatorTest, CountsWarmUpsErrorsDropsAndMismatchesAsAnswers) {
  OnlineEvaluator online({}, info_, projector_, scans_);
  StreamAnswer warming;
  warming.sequence = 0;
  warming.response.mutable_warming_up()->set_gap("2 scans lost");
  online.Evaluate(warming);
  StreamAnswer error;
  error.sequence = 1;
  error.response.mutable_error()->set_code(14);
  error.response.mutable_error()->set_message("busy");
  online.Evaluate(error);
  StreamAnswer beyond = Answer(99, {Truth(1)});  // not a scan of the drive
  online.Evaluate(beyond);
  StreamAnswer flagged = Answer(0, {});
  flagged.response.mutable_prediction()->add_sensor_mismatch()->set_reason("range");
  online.Evaluate(flagged);
  online.Evaluate(flagged);
  online.CountDropped();
  online.CountRefused("4 scans unanswered");
  const OnlineResults r = online.Results();
  EXPECT_EQ(r.answered, 7);
  EXPECT_EQ(r.warming, 1);
  EXPECT_EQ(r.rewarms, 1);
  EXPECT_EQ(r.predictions, 2);
  EXPECT_EQ(r.dropped, 1);
  EXPECT_EQ(r.errors, (std::map<std::string, int>{
                          {"14 busy", 1}, {"dropped by the client: 4 scans unanswered", 1}}));
  EXPECT_EQ(r.sensor_mismatch, (std::map<std::string, int>{{"range", 2}}));
  EXPECT_EQ(r.latency.size(), 4u);  // the answers to scans of the drive
}

TEST_F(OnlineEvaluatorTest, WritesThePredictedCloudsAndTheBirdsEyeViewsOfOneFrame) {
  const fs::path dir = fs::path(::testing::TempDir()) / "online_evaluation_files";
  fs::remove_all(dir);
  fs::create_directories(dir);
  EvaluationSetup setup;
  setup.out = dir.string();
  setup.format = "ply";
  setup.bev_png = (dir / "bev").string();
  setup.bev_frame = 1;
  OnlineEvaluator online(setup, info_, projector_, scans_);
  online.Evaluate(Answer(0, {Truth(1), Truth(2)}));
  online.Evaluate(Answer(1, {Truth(2), Truth(3)}));
  EXPECT_FALSE(online.Results().write_failed);
  for (const char* name : {"000000_step1.ply", "000000_step2.ply", "000001_step2.ply",
                           "bev_step1.png", "bev_step2.png"}) {
    EXPECT_TRUE(fs::exists(dir / name)) << name;
  }
  EXPECT_FALSE(fs::exists(dir / "000000_step1.bin"));

  std::ofstream(dir / "a_file") << "x";
  setup.out = (dir / "a_file" / "sub").string();  // cannot be a folder
  OnlineEvaluator failing(setup, info_, projector_, scans_);
  failing.Evaluate(Answer(0, {Truth(1)}));
  EXPECT_TRUE(failing.Results().write_failed);
}

TEST(EvaluationThread, EvaluatesEveryAnswerInOrderBeforeFinishing) {
  std::vector<uint64_t> seen;
  {
    EvaluationThread thread([&](const StreamAnswer& a) { seen.push_back(a.sequence); });
    for (uint64_t i = 0; i < 200; ++i) {
      StreamAnswer a;
      a.sequence = i;
      thread.Push(a);
    }
    thread.Finish();
    EXPECT_EQ(seen.size(), 200u);
  }
  for (uint64_t i = 0; i < seen.size(); ++i) ASSERT_EQ(seen[i], i);
}

}  // namespace
}  // namespace lidarcast::client
