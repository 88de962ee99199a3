#include "lidarcast/server/session_store.h"

#include <gtest/gtest.h>

#include <thread>

#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/server/batcher.h"
#include "manual_time.h"
#include "synthetic_scan.h"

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

// A sensor driving 0.5 m forward per scan past a static scene, as range images.
class DrivingSensor {
 public:
  DrivingSensor() : sensor_(Sensor()), projector_(*RangeProjector::Create(sensor_)) {
    base_ = testing::SyntheticScan(sensor_);
  }
  static SensorConfig Sensor() {
    SensorConfig s = *SensorPreset("hdl64e");
    s.width = 512;
    return s;
  }
  std::vector<float> ScanAt(int k) const {
    PointCloud moved = base_;
    for (Eigen::Vector3f& p : moved.points) p.x() -= 0.5f * k;
    return projector_.Project(moved, {false}).range;
  }
  const RangeProjector& projector() const { return projector_; }
  int pixels() const { return sensor_.height * sensor_.width; }

 private:
  SensorConfig sensor_;
  RangeProjector projector_;
  PointCloud base_;
};

TEST(SensorSession, PlacesWindowsWithoutPosesByItsOwnOdometry) {
  const DrivingSensor drive;
  SensorSession s("car-1", 3, drive.pixels(), {}, &drive.projector());
  PredictorInput window;
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(s.Accept(10 + k, 100000 * (k + 1), drive.ScanAt(k), std::nullopt, &window).ok());
  }
  ASSERT_EQ(window.past_poses.size(), 3u);
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(window.past_poses[j].translation().x(), 0.5 * j, 0.05) << j;
    EXPECT_NEAR(window.past_poses[j].translation().y(), 0.0, 0.05) << j;
  }
  // A scan taken back and sent again is placed where it was, not registered a second time.
  ASSERT_TRUE(s.Accept(13, 400000, drive.ScanAt(3), std::nullopt, &window).ok());
  const std::vector<Pose> before = window.past_poses;
  ASSERT_TRUE(s.Revert(13));
  ASSERT_TRUE(s.Accept(13, 400000, drive.ScanAt(3), std::nullopt, &window).ok());
  ASSERT_EQ(window.past_poses.size(), 3u);
  for (int j = 0; j < 3; ++j) EXPECT_TRUE(window.past_poses[j].isApprox(before[j])) << j;
  // One lost scan is bridged: the window's poses go on in one run.
  ASSERT_TRUE(s.Accept(15, 600000, drive.ScanAt(5), std::nullopt, &window).ok());
  ASSERT_TRUE(s.Accept(16, 700000, drive.ScanAt(6), std::nullopt, &window).ok());
  ASSERT_TRUE(s.Accept(17, 800000, drive.ScanAt(7), std::nullopt, &window).ok());
  ASSERT_EQ(window.past_poses.size(), 3u);
  EXPECT_NEAR(window.past_poses[2].translation().x() - window.past_poses[0].translation().x(), 1.0,
              0.05);
  // Time going back starts the odometry over: no poses until the window is full again.
  absl::StatusOr<AcceptedScan> back = s.Accept(18, 100000, drive.ScanAt(8), std::nullopt, &window);
  ASSERT_TRUE(back.ok());
  EXPECT_TRUE(back->window_restarted);
  window = {};
  ASSERT_TRUE(s.Accept(19, 200000, drive.ScanAt(9), std::nullopt, &window).ok());
  ASSERT_TRUE(s.Accept(20, 300000, drive.ScanAt(10), std::nullopt, &window).ok());
  ASSERT_EQ(window.past_poses.size(), 3u);
  EXPECT_TRUE(window.past_poses[0].isApprox(Pose::Identity()));
  EXPECT_NEAR(window.past_poses[2].translation().x(), 1.0, 0.05);
}

TEST(SensorSession, JoinsTheRunsOfAWindowWhereTheOdometryLostTrack) {
  const DrivingSensor drive;
  SensorSession s("car-1", 3, drive.pixels(), {}, &drive.projector());
  PredictorInput window;
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(s.Accept(k + 1, 100000 * (k + 1), drive.ScanAt(k), std::nullopt, &window).ok());
  }
  // The next scan is of somewhere else (the scene 60 m away, outside the map): the odometry
  // starts over there, the window goes on, its
  // older frames placed before it by their own run's motion.
  ASSERT_TRUE(s.Accept(4, 400000, drive.ScanAt(120), std::nullopt, &window).ok());
  ASSERT_EQ(window.past_poses.size(), 3u);
  EXPECT_TRUE(window.past_poses[2].isApprox(Pose::Identity()));
  EXPECT_NEAR(window.past_poses[1].translation().x(), -0.5, 0.05);
  EXPECT_NEAR(window.past_poses[0].translation().x(), -1.0, 0.05);
  EXPECT_NEAR(window.past_poses[0].translation().y(), 0.0, 0.05);
}

TEST(SensorSession, TheClientsPosesWinOverTheOdometry) {
  const DrivingSensor drive;
  SensorSession s("car-1", 2, drive.pixels(), {}, &drive.projector());
  PredictorInput window;
  Pose given = Pose::Identity();
  given.translation() = Eigen::Vector3d(7, 8, 9);
  for (int k = 0; k < 2; ++k) {
    ASSERT_TRUE(s.Accept(k + 1, 100000 * (k + 1), drive.ScanAt(k), given, &window).ok());
  }
  ASSERT_EQ(window.past_poses.size(), 2u);
  EXPECT_TRUE(window.past_poses[1].isApprox(given));
  // Without a projector there is no odometry.
  SensorSession plain("car-2", 2, drive.pixels(), {});
  for (int k = 0; k < 2; ++k) {
    ASSERT_TRUE(plain.Accept(k + 1, 0, drive.ScanAt(k), std::nullopt, &window).ok());
  }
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

// A window's callback holds its session, so the session must not hold the window.
TEST(SensorSession, HoldsItsLatestWindowOnlyUntilItIsAnswered) {
  SensorSession s("car-1", 3, 4, {});
  auto first = std::make_shared<WorkItem>();
  EXPECT_EQ(s.ExchangeLatestWindow(first), nullptr);
  auto second = std::make_shared<WorkItem>();
  EXPECT_EQ(s.ExchangeLatestWindow(second), first);
  std::weak_ptr<WorkItem> answered = second;
  second.reset();  // answered: the batcher let it go
  EXPECT_TRUE(answered.expired());
  EXPECT_EQ(s.ExchangeLatestWindow(nullptr), nullptr);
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
