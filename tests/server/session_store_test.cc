#include "lidarcast/server/session_store.h"

#include <gtest/gtest.h>

#include <thread>

#include "manual_time.h"

namespace lidarcast::server {
namespace {

std::vector<float> Image(int pixels, float value) { return std::vector<float>(pixels, value); }

TEST(SensorSession, WarmsUpThenGivesTheLastPScansOldestFirst) {
  SensorSession s("car-1", 3, 4, {});
  PredictorInput window;
  EXPECT_EQ(s.Accept(10, 0, Image(4, 1.0f), std::nullopt, &window)->scans_needed, 2);
  EXPECT_EQ(s.Accept(11, 0, Image(4, 2.0f), std::nullopt, &window)->scans_needed, 1);
  EXPECT_EQ(s.Accept(12, 0, Image(4, 3.0f), std::nullopt, &window)->scans_needed, 0);
  ASSERT_EQ(window.past_ranges.size(), 3u);
  EXPECT_FLOAT_EQ(window.past_ranges[0][0], 1.0f);
  EXPECT_FLOAT_EQ(window.past_ranges[2][0], 3.0f);
  EXPECT_EQ(s.Accept(13, 0, Image(4, 4.5f), std::nullopt, &window)->scans_needed, 0);
  EXPECT_FLOAT_EQ(window.past_ranges[0][0], 2.0f);
  EXPECT_FLOAT_EQ(window.past_ranges[2][3], 4.5f);
  EXPECT_TRUE(window.past_poses.empty());
}

TEST(SensorSession, RejectsOutOfOrderAndDuplicateScansWithoutChange) {
  SensorSession s("car-1", 2, 4, {});
  PredictorInput window;
  ASSERT_TRUE(s.Accept(5, 0, Image(4, 1.0f), std::nullopt, &window).ok());
  ASSERT_TRUE(s.Accept(6, 0, Image(4, 2.0f), std::nullopt, &window).ok());
  absl::StatusOr<AcceptedScan> duplicate = s.Accept(6, 0, Image(4, 9.0f), std::nullopt, &window);
  EXPECT_EQ(duplicate.status().code(), absl::StatusCode::kAlreadyExists);
  absl::StatusOr<AcceptedScan> older = s.Accept(4, 0, Image(4, 9.0f), std::nullopt, &window);
  EXPECT_EQ(older.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(older.status().message().find("out of order"), std::string::npos);
  EXPECT_EQ(s.scans_accepted(), 2u);
  ASSERT_EQ(s.Accept(7, 0, Image(4, 3.0f), std::nullopt, &window)->scans_needed, 0);
  EXPECT_FLOAT_EQ(window.past_ranges[0][0], 2.0f);  // the rejected scans left no trace
}

TEST(SensorSession, StoresRangesIn2mmStepsAndKeepsInvalidPixels) {
  SensorSession s("a", 1, 3, {});
  PredictorInput window;
  ASSERT_EQ(s.Accept(1, 0, {12.3456f, -1.0f, 0.0f}, std::nullopt, &window)->scans_needed, 0);
  EXPECT_NEAR(window.past_ranges[0][0], 12.3456f, 0.001f);
  EXPECT_EQ(window.past_ranges[0][1], -1.0f);
  EXPECT_EQ(window.past_ranges[0][2], -1.0f);
}

TEST(SensorSession, ClosedSessionsAcceptNothing) {
  SensorSession s("a", 1, 1, {});
  s.Close();
  PredictorInput window;
  EXPECT_EQ(s.Accept(1, 0, {1.0f}, std::nullopt, &window).status().code(),
            absl::StatusCode::kFailedPrecondition);
}

TEST(SessionStore, CapsSessionsAndFreesSlotsOnRemove) {
  SessionStore store(2);
  auto make = [](const std::string& id) {
    return [id] { return std::make_shared<SensorSession>(id, 1, 1, SessionSettings{}); };
  };
  ASSERT_TRUE(store.GetOrCreate("a", make("a")).ok());
  ASSERT_TRUE(store.GetOrCreate("b", make("b")).ok());
  EXPECT_TRUE(store.GetOrCreate("a", make("a")).ok());  // existing: no new slot
  EXPECT_EQ(store.GetOrCreate("c", make("c")).status().code(),
            absl::StatusCode::kResourceExhausted);
  EXPECT_NE(store.Remove("a"), nullptr);
  EXPECT_EQ(store.Remove("a"), nullptr);
  EXPECT_TRUE(store.GetOrCreate("c", make("c")).ok());
  EXPECT_EQ(store.size(), 2);
}

TEST(SessionStore, ReplaceClosesTheOldSessionOfTheSensor) {
  SessionStore store(4);
  auto first = std::make_shared<SensorSession>("a", 1, 1, SessionSettings{});
  auto second = std::make_shared<SensorSession>("a", 1, 1, SessionSettings{});
  ASSERT_TRUE(store.Replace(first).ok());
  ASSERT_TRUE(store.Replace(second).ok());
  EXPECT_TRUE(first->closed());
  EXPECT_EQ(store.Find("a"), second);
  EXPECT_EQ(store.size(), 1);
  EXPECT_EQ(store.Remove("a", first.get()), nullptr);  // only the current one is removed
  EXPECT_EQ(store.Remove("a", second.get()), second);
}

TEST(SessionStore, ExpiresIdlePredictNextSessionsButNotStreams) {
  testing::ManualTime time;
  SessionStore store(4, 16, &time);
  SessionSettings settings;
  settings.time = &time;
  SessionSettings stream = settings;
  stream.stream_owned = true;
  ASSERT_TRUE(store.Replace(std::make_shared<SensorSession>("s", 1, 1, stream)).ok());
  ASSERT_TRUE(store.Replace(std::make_shared<SensorSession>("u", 1, 1, settings)).ok());
  EXPECT_TRUE(store.ExpireIdle(std::chrono::milliseconds(5)).empty());
  time.Advance(std::chrono::milliseconds(6));
  EXPECT_EQ(store.ExpireIdle(std::chrono::milliseconds(5)), std::vector<std::string>{"u"});
  EXPECT_NE(store.Find("s"), nullptr);
  EXPECT_EQ(store.Find("u"), nullptr);
}

TEST(SessionStore, ConcurrentCreatesOfOneSensorShareOneSession) {
  SessionStore store(100);
  std::vector<std::thread> threads;
  std::vector<std::shared_ptr<SensorSession>> got(8);
  for (int i = 0; i < 8; ++i) {
    threads.emplace_back([&, i] {
      got[i] = *store.GetOrCreate(
          "x", [] { return std::make_shared<SensorSession>("x", 1, 1, SessionSettings{}); });
    });
  }
  for (auto& t : threads) t.join();
  for (auto& g : got) EXPECT_EQ(g, got[0]);
  EXPECT_EQ(store.size(), 1);
}

}  // namespace
TEST(SensorSession, RevertTakesBackOnlyTheLastScanSoThatItsRetryIsAccepted) {
  SensorSession s("car-1", 2, 4, {});
  PredictorInput window;
  ASSERT_TRUE(s.Accept(5, 0, Image(4, 1.0f), std::nullopt, &window).ok());
  ASSERT_TRUE(s.Accept(6, 0, Image(4, 2.0f), std::nullopt, &window).ok());
  ASSERT_TRUE(s.Accept(7, 0, Image(4, 3.0f), std::nullopt, &window).ok());
  EXPECT_FALSE(s.Revert(6));  // not the last one
  EXPECT_TRUE(s.Revert(7));
  EXPECT_FALSE(s.Revert(7));  // once
  EXPECT_EQ(s.scans_accepted(), 2u);
  // The retry is accepted and the window is as if the first try had never come.
  ASSERT_EQ(s.Accept(7, 0, Image(4, 3.5f), std::nullopt, &window)->scans_needed, 0);
  EXPECT_FLOAT_EQ(window.past_ranges[0][0], 2.0f);
  EXPECT_FLOAT_EQ(window.past_ranges[1][0], 3.5f);
  // Reverting restores the slot the scan overwrote.
  ASSERT_TRUE(s.Revert(7));
  ASSERT_TRUE(s.Accept(7, 0, Image(4, 4.0f), std::nullopt, &window).ok());
  EXPECT_FLOAT_EQ(window.past_ranges[0][0], 2.0f);
  EXPECT_FLOAT_EQ(window.past_ranges[1][0], 4.0f);
}

TEST(SensorSession, RefusesSequenceJumpsBeyondTheLimitWithoutChange) {
  SessionSettings settings;
  settings.max_sequence_jump = 100;
  SensorSession s("car-1", 2, 4, settings);
  PredictorInput window;
  ASSERT_TRUE(s.Accept(5, 0, Image(4, 1.0f), std::nullopt, &window).ok());
  absl::StatusOr<AcceptedScan> jump =
      s.Accept(~uint64_t{0}, 0, Image(4, 2.0f), std::nullopt, &window);
  EXPECT_EQ(jump.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(jump.status().message().find("jumps more than 100"), std::string::npos);
  EXPECT_TRUE(s.Accept(105, 0, Image(4, 2.0f), std::nullopt, &window).ok());
  EXPECT_EQ(s.scans_accepted(), 2u);
}

TEST(SessionStore, ASessionOfAnotherOwnerIsNotTakenOver) {
  SessionStore store(4);
  SessionSettings a, b;
  a.owner = "token:a";
  b.owner = "token:b";
  auto first = std::make_shared<SensorSession>("car-1", 2, 4, a);
  ASSERT_TRUE(store.Replace(first).ok());
  auto other = std::make_shared<SensorSession>("car-1", 2, 4, b);
  EXPECT_EQ(store.Replace(other).code(), absl::StatusCode::kPermissionDenied);
  EXPECT_EQ(store.Find("car-1").get(), first.get());
  EXPECT_FALSE(first->closed());
  auto same = std::make_shared<SensorSession>("car-1", 2, 4, a);
  EXPECT_TRUE(store.Replace(same).ok());  // a reconnect of the same owner takes it over
  EXPECT_TRUE(first->closed());
}

}  // namespace lidarcast::server
