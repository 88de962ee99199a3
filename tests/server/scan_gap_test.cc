#include "lidarcast/server/scan_gap.h"

#include <gtest/gtest.h>

#include "lidarcast/server/sensor_session.h"

namespace lidarcast::server {
namespace {

constexpr int64_t kPeriod = 100000;  // 10 Hz

ScanGap Gap(uint64_t a, int64_t ta, uint64_t b, int64_t tb) {
  return FindGap(a, ta, b, tb, kPeriod, 0.2);
}

TEST(FindGap, ConsecutiveScansAreNoGapWithOrWithoutTimestamps) {
  EXPECT_FALSE(Gap(4, 0, 5, 0).found);
  EXPECT_FALSE(Gap(4, 400000, 5, 500000).found);
  EXPECT_FALSE(Gap(4, 400000, 5, 515000).found);  // 15% late: within the tolerance
  EXPECT_FALSE(Gap(4, 400000, 5, 0).found);       // one timestamp missing: sequence decides
}

TEST(FindGap, SequenceNumbersSkippedAreLostScans) {
  const ScanGap g = Gap(5, 0, 9, 0);
  EXPECT_TRUE(g.found);
  EXPECT_EQ(g.missing, 3);
  EXPECT_TRUE(g.fillable);
  EXPECT_EQ(g.why, "scans 6 to 8 are missing");
  EXPECT_EQ(Gap(5, 0, 7, 0).why, "scan 6 is missing");
  // The same gap told by both.
  const ScanGap both = Gap(5, 500000, 9, 900000);
  EXPECT_TRUE(both.found);
  EXPECT_EQ(both.missing, 3);
  EXPECT_TRUE(both.fillable);
}

TEST(FindGap, TimestampsFindGapsTheSequenceNumbersHide) {
  // Consecutive numbers, three periods apart: two scans lost before they were numbered.
  const ScanGap late = Gap(5, 500000, 6, 800000);
  EXPECT_TRUE(late.found);
  EXPECT_EQ(late.missing, 2);
  EXPECT_FALSE(late.fillable);
  EXPECT_NE(late.why.find("1 sequence numbers but 3 periods"), std::string::npos) << late.why;
  // Backwards and equal timestamps.
  const ScanGap back = Gap(5, 500000, 6, 470000);
  EXPECT_TRUE(back.found);
  EXPECT_FALSE(back.fillable);
  EXPECT_NE(back.why.find("30.0 ms before"), std::string::npos) << back.why;
  EXPECT_TRUE(Gap(5, 500000, 6, 500000).found);
  // A step off the period by more than the tolerance: 130 ms at 10 Hz.
  const ScanGap odd = Gap(5, 500000, 6, 630000);
  EXPECT_TRUE(odd.found);
  EXPECT_FALSE(odd.fillable);
  EXPECT_NE(odd.why.find("130.0 ms after scan 5, not a whole number of the 100.0 ms period"),
            std::string::npos)
      << odd.why;
  // Extreme timestamps do not overflow.
  EXPECT_TRUE(Gap(5, INT64_MIN + 1, 6, INT64_MAX).found);
  EXPECT_TRUE(Gap(5, INT64_MAX, 6, INT64_MIN + 1).found);
}

std::vector<float> Image(float value) { return std::vector<float>(4, value); }

SessionSettings Policy(GapPolicy policy) {
  SessionSettings s;
  s.gap_policy = policy;
  s.period_us = kPeriod;
  return s;
}

TEST(SensorSessionGaps, RewarmRestartsTheWindowAndSaysWhatWasLost) {
  SensorSession s("car-1", 3, 4, Policy(GapPolicy::kRewarm));
  PredictorInput window;
  for (uint64_t q = 1; q <= 3; ++q)
    ASSERT_TRUE(s.Accept(q, 0, Image(q), std::nullopt, &window).ok());
  absl::StatusOr<AcceptedScan> after_gap = s.Accept(6, 0, Image(6), std::nullopt, &window);
  ASSERT_TRUE(after_gap.ok());
  EXPECT_EQ(after_gap->scans_needed, 2);
  EXPECT_TRUE(after_gap->window_restarted);
  EXPECT_EQ(after_gap->missing_scans, 2);
  EXPECT_EQ(after_gap->gap, "scans 4 to 5 are missing");
  EXPECT_EQ(s.Accept(7, 0, Image(7), std::nullopt, &window)->scans_needed, 1);
  absl::StatusOr<AcceptedScan> full = s.Accept(8, 0, Image(8), std::nullopt, &window);
  ASSERT_EQ(full->scans_needed, 0);
  EXPECT_EQ(full->filled_inputs, 0);
  EXPECT_FLOAT_EQ(window.past_ranges[0][0], 6.0f);
  EXPECT_FLOAT_EQ(window.past_ranges[2][0], 8.0f);
  // A timestamp gap restarts it as well.
  ASSERT_EQ(s.Accept(9, 900000, Image(9), std::nullopt, &window)->scans_needed, 0);
  EXPECT_TRUE(s.Accept(10, 1300000, Image(10), std::nullopt, &window)->window_restarted);
}

TEST(SensorSessionGaps, FillUsesTheLastPredictionOrAnEmptyScanAndCountsWhatItFilled) {
  SensorSession s("car-1", 3, 4, Policy(GapPolicy::kFill));
  PredictorInput window;
  for (uint64_t q = 1; q <= 3; ++q)
    ASSERT_TRUE(s.Accept(q, 0, Image(q), std::nullopt, &window).ok());
  // The answer to scan 3 predicted 4 and 5 as ranges 40 and 50 m (wire codes: 2 mm steps).
  const auto code = [](float m) { return static_cast<uint16_t>(m / 0.002f + 0.5f); };
  s.RememberPrediction(
      3, {std::vector<uint16_t>(4, code(40.0f)), std::vector<uint16_t>(4, code(50.0f))});
  absl::StatusOr<AcceptedScan> filled = s.Accept(5, 0, Image(5), std::nullopt, &window);
  ASSERT_TRUE(filled.ok());
  EXPECT_EQ(filled->scans_needed, 0);
  EXPECT_FALSE(filled->window_restarted);
  EXPECT_EQ(filled->missing_scans, 1);
  EXPECT_EQ(filled->filled_inputs, 1);
  EXPECT_FLOAT_EQ(window.past_ranges[0][0], 3.0f);
  EXPECT_NEAR(window.past_ranges[1][0], 40.0f, 0.002f);  // scan 4, as predicted
  EXPECT_FLOAT_EQ(window.past_ranges[2][0], 5.0f);
  // Scans 6 and 7 lost: nothing predicted them (the answer kept is of scan 3, two steps), so
  // they stand in as empty scans.
  absl::StatusOr<AcceptedScan> empty = s.Accept(8, 0, Image(8), std::nullopt, &window);
  EXPECT_EQ(empty->filled_inputs, 2);
  EXPECT_FLOAT_EQ(window.past_ranges[0][0], -1.0f);
  EXPECT_FLOAT_EQ(window.past_ranges[1][0], -1.0f);
  EXPECT_FLOAT_EQ(window.past_ranges[2][0], 8.0f);
  // A gap of P or more scans, or an irregular one, is not filled: the window restarts.
  EXPECT_TRUE(s.Accept(12, 0, Image(12), std::nullopt, &window)->window_restarted);
  ASSERT_TRUE(s.Accept(13, 1300000, Image(13), std::nullopt, &window).ok());
  EXPECT_TRUE(s.Accept(14, 1250000, Image(14), std::nullopt, &window)->window_restarted);
}

TEST(SensorSessionGaps, FilledScansGetInterpolatedPosesAndRevertTakesTheFillBack) {
  SensorSession s("car-1", 3, 4, Policy(GapPolicy::kFill));
  PredictorInput window;
  auto at = [](double x) {
    Pose p = Pose::Identity();
    p.translation().x() = x;
    return p;
  };
  ASSERT_TRUE(s.Accept(1, 0, Image(1), at(0.0), &window).ok());
  ASSERT_TRUE(s.Accept(2, 0, Image(2), at(1.0), &window).ok());
  ASSERT_EQ(s.Accept(4, 0, Image(4), at(3.0), &window)->filled_inputs, 1);
  ASSERT_EQ(window.past_poses.size(), 3u);
  EXPECT_DOUBLE_EQ(window.past_poses[1].translation().x(), 2.0);
  // The retry of scan 4 after its window was refused sees the session as before scan 4.
  ASSERT_TRUE(s.Revert(4));
  EXPECT_EQ(s.scans_accepted(), 2u);
  absl::StatusOr<AcceptedScan> retry = s.Accept(4, 0, Image(4.5f), at(3.0), &window);
  EXPECT_EQ(retry->filled_inputs, 1);
  EXPECT_FLOAT_EQ(window.past_ranges[0][0], 2.0f);
  EXPECT_FLOAT_EQ(window.past_ranges[2][0], 4.5f);
}

}  // namespace
}  // namespace lidarcast::server
