#include "lidarcast/client_tools/load_tally.h"

#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <vector>

namespace lidarcast::client {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

v1::StreamPredictResponse Prediction(int filled_inputs = 0, bool mismatch = false) {
  v1::StreamPredictResponse r;
  v1::Prediction* p = r.mutable_prediction();
  p->set_predictor("net/3");
  p->set_filled_inputs(filled_inputs);
  if (mismatch) p->add_sensor_mismatch()->set_reason("range");
  return r;
}

v1::StreamPredictResponse Warming(const std::string& gap = "") {
  v1::StreamPredictResponse r;
  r.mutable_warming_up()->set_gap(gap);
  return r;
}

v1::StreamPredictResponse Error(absl::StatusCode code) {
  v1::StreamPredictResponse r;
  r.mutable_error()->set_code(static_cast<int>(code));
  return r;
}

std::vector<std::string> Outcomes(const LoadCounts& c) {
  std::vector<std::string> out;
  for (const LoadSample& s : c.samples) out.push_back(s.outcome);
  return out;
}

class LoadTallyTest : public ::testing::Test {
 protected:
  const Clock::time_point start_ = Clock::time_point() + std::chrono::seconds(100);
  const Clock::time_point measure_from_ = start_ + std::chrono::seconds(1);
  LoadTally tally_{2, start_, measure_from_, /*budget_s=*/0.1};
};

TEST_F(LoadTallyTest, CountsEachKindOfAnswerAndMeasuresOnlyAfterTheWarmUp) {
  for (int i = 0; i < 7; ++i) tally_.CountSent();
  tally_.CountDropped();
  const Clock::time_point early = start_ + milliseconds(100);
  const Clock::time_point later = measure_from_ + milliseconds(200);
  tally_.RecordAnswer(0, Warming(), early, early + milliseconds(5));
  tally_.RecordAnswer(0, Prediction(), early, early + milliseconds(500));  // not measured
  tally_.RecordAnswer(0, Prediction(), later, later + milliseconds(50));
  tally_.RecordAnswer(0, Prediction(0, true), later, later + milliseconds(150));  // late
  tally_.RecordAnswer(1, Error(absl::StatusCode::kUnavailable), later, later);
  tally_.RecordAnswer(1, Warming("3 scans lost"), later, later + milliseconds(1));
  tally_.RecordAnswer(1, Prediction(2), later, later + milliseconds(20));
  const LoadCounts c = tally_.Take();
  EXPECT_EQ(c.sent, 7);
  EXPECT_EQ(c.dropped, 1);
  EXPECT_EQ(c.answered, 7);
  EXPECT_EQ(c.predictions, 4);
  EXPECT_EQ(c.predictions_full, 3);
  EXPECT_EQ(c.predictions_filled, 1);
  EXPECT_EQ(c.warming, 2);
  EXPECT_EQ(c.rewarms, 1);
  EXPECT_EQ(c.errors, (std::map<std::string, int64_t>{{"UNAVAILABLE", 1}}));
  EXPECT_EQ(c.answered_by, "net/3");
  EXPECT_EQ(c.sensor_mismatch, 1);
  EXPECT_EQ(c.measured_predictions, 3);
  ASSERT_EQ(c.latency.size(), 3u);
  EXPECT_NEAR(c.latency[0], 0.05, 1e-9);
  EXPECT_NEAR(c.latency[1], 0.15, 1e-9);
  EXPECT_NEAR(c.latency[2], 0.02, 1e-9);
  EXPECT_EQ(c.late, 1);
  ASSERT_EQ(c.sensors.size(), 2u);
  EXPECT_EQ(c.sensors[0].predictions, 3);
  EXPECT_EQ(c.sensors[0].warming, 1);
  EXPECT_EQ(c.sensors[1].errors, 1);
  EXPECT_EQ(c.sensors[1].warming, 1);
  EXPECT_EQ(Outcomes(c),
            (std::vector<std::string>{"warming_up", "prediction", "prediction", "prediction",
                                      "UNAVAILABLE", "warming_up", "prediction"}));
  EXPECT_EQ(c.samples[0].sensor, 0);
  EXPECT_NEAR(c.samples[0].sent_s, 0.1, 1e-9);
  EXPECT_NEAR(c.samples[0].latency_ms, 5, 1e-6);
  EXPECT_NEAR(c.samples[4].sent_s, 1.2, 1e-9);
}

TEST_F(LoadTallyTest, LongestGapCountsNonPredictionsInARowAfterTheFirstPrediction) {
  const Clock::time_point t = start_;
  for (const v1::StreamPredictResponse& r :
       {Warming(), Warming(), Prediction(), Error(absl::StatusCode::kInternal), Warming("gap"),
        Warming(), Prediction(), Error(absl::StatusCode::kInternal)}) {
    tally_.RecordAnswer(1, r, t, t);
  }
  const LoadCounts c = tally_.Take();
  EXPECT_EQ(c.sensors[1].longest_gap, 3);
  EXPECT_EQ(c.sensors[1].gap, 1);
  EXPECT_EQ(c.sensors[0].longest_gap, 0);
}

TEST_F(LoadTallyTest, DisconnectsAddTheAbandonedAnswersAndTakeMovesTheSamplesOut) {
  tally_.CountDisconnect(3);
  tally_.CountDisconnect(0);
  tally_.CountError("UNAVAILABLE");
  tally_.SetReconnects(1, 4);
  tally_.CountSent();
  tally_.RecordAnswer(0, Prediction(), start_, start_);
  const LoadTally::Progress p = tally_.progress();
  EXPECT_EQ(p.sent, 1);
  EXPECT_EQ(p.answered, 1);
  EXPECT_EQ(p.predictions, 1);
  const LoadCounts first = tally_.Take();
  EXPECT_EQ(first.abandoned, 3);
  EXPECT_EQ(first.disconnects, 2);
  EXPECT_EQ(first.errors.at("UNAVAILABLE"), 1);
  EXPECT_EQ(first.sensors[1].reconnects, 4);
  EXPECT_EQ(first.samples.size(), 1u);
  const LoadCounts second = tally_.Take();
  EXPECT_TRUE(second.samples.empty());
  EXPECT_EQ(second.answered, 1);
}

}  // namespace
}  // namespace lidarcast::client
