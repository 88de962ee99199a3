// What a load test is asked for and what it sends: the options' checks, the sensor counts a
// sweep runs, the scans each sensor replays.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "lidarcast/client_tools/load_options.h"
#include "lidarcast/client_tools/load_sequences.h"
#include "lidarcast/client_tools/load_sweep.h"
#include "lidarcast/io/wire_format.h"

namespace lidarcast::client {
namespace {

TEST(LoadOptions, ModeIsStreamOrUnary) {
  EXPECT_EQ(*ParseLoadMode("stream"), LoadMode::kStream);
  EXPECT_EQ(*ParseLoadMode("unary"), LoadMode::kUnary);
  const absl::StatusOr<LoadMode> bad = ParseLoadMode("batch");
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(bad.status().message(), "--mode is stream or unary");
}

TEST(LoadOptions, ValidationRejectsARateThatIsNotPositiveAndABadDropper) {
  LoadOptions o;
  EXPECT_TRUE(ValidateLoadOptions(o).ok());
  for (double rate : {0.0, -1.0, std::nan("")}) {
    o.rate = rate;
    const absl::Status st = ValidateLoadOptions(o);
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << rate;
    EXPECT_EQ(st.message(), "--rate must be > 0");
  }
  o.rate = 10;
  std::vector<uint64_t> streams;
  o.dropper_for = [&](uint64_t stream) -> absl::StatusOr<ScanDropper> {
    streams.push_back(stream);
    return absl::InvalidArgumentError("--drop_rate is in [0, 1)");
  };
  EXPECT_EQ(ValidateLoadOptions(o).message(), "--drop_rate is in [0, 1)");
  EXPECT_EQ(streams, std::vector<uint64_t>{0});
}

// The sensor counts run, for a server that holds up to `capacity` sensors.
std::vector<int> CountsRun(const LoadOptions& options, int capacity, int* found) {
  std::vector<int> counts;
  absl::StatusOr<int> held = RunSensorCounts(options, [&](int n) -> absl::StatusOr<bool> {
    counts.push_back(n);
    return n <= capacity;
  });
  EXPECT_TRUE(held.ok()) << held.status();
  *found = held.value_or(-1);
  return counts;
}

TEST(RunSensorCounts, SweepDoublesUntilAMissThenStepsUpFromTheLastHeld) {
  LoadOptions o;
  o.sweep = true;
  o.sweep_max = 64;
  int found = 0;
  EXPECT_EQ(CountsRun(o, 5, &found), (std::vector<int>{1, 2, 4, 8, 5, 6}));
  EXPECT_EQ(found, 5);
  EXPECT_EQ(CountsRun(o, 100, &found), (std::vector<int>{1, 2, 4, 8, 16, 32, 64}));
  EXPECT_EQ(found, 64);
  EXPECT_EQ(CountsRun(o, 0, &found), (std::vector<int>{1}));
  EXPECT_EQ(found, 0);
}

TEST(RunSensorCounts, WithoutASweepRunsOnceAtLeastOneSensorAndStopsAtAnError) {
  LoadOptions o;
  o.sensors = 6;
  int found = 0;
  EXPECT_EQ(CountsRun(o, 10, &found), std::vector<int>{6});
  EXPECT_EQ(found, 6);
  EXPECT_EQ(CountsRun(o, 3, &found), std::vector<int>{6});
  EXPECT_EQ(found, 0);
  o.sensors = 0;
  EXPECT_EQ(CountsRun(o, 10, &found), std::vector<int>{1});
  o.sweep = true;
  int calls = 0;
  const absl::StatusOr<int> failed = RunSensorCounts(o, [&](int) -> absl::StatusOr<bool> {
    ++calls;
    return absl::UnavailableError("server gone");
  });
  EXPECT_EQ(failed.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(calls, 1);
}

// A drive of `frames` clouds, cloud i a single point at x = i, with a pose per frame.
RecordedDrive PointDrive(int frames) {
  std::vector<Pose> poses(frames, Pose::Identity());
  for (int i = 0; i < frames; ++i) poses[i].translation().x() = 10.0 * i;
  return RecordedDrive("points", frames,
                       [](int i) -> absl::StatusOr<PointCloud> {
                         PointCloud c;
                         c.points.emplace_back(static_cast<float>(i), 0.f, 0.f);
                         return c;
                       },
                       poses, {});
}

float FirstX(const v1::Scan& scan) {
  return DecodePoints(scan.data(), false, scan.data().size())->points[0].x();
}

TEST(ScansToReplay, TakesTheFirstFramesWithTheirPosesAndNeedsTwo) {
  const RecordedDrive drive = PointDrive(10);
  const ScanPosesOf with_poses = [](const RecordedDrive& d) { return d.poses(); };
  absl::StatusOr<std::vector<v1::Scan>> scans = ScansToReplay(drive, 4, with_poses);
  ASSERT_TRUE(scans.ok()) << scans.status();
  ASSERT_EQ(scans->size(), 4u);
  EXPECT_FLOAT_EQ(FirstX((*scans)[3]), 3);
  ASSERT_TRUE((*scans)[2].has_pose());
  EXPECT_DOUBLE_EQ((*scans)[2].pose().matrix(3), 20);       // row 0, column 3: x
  EXPECT_EQ(ScansToReplay(drive, 1, nullptr)->size(), 2u);  // at least 2
  EXPECT_FALSE(ScansToReplay(drive, 4, nullptr)->front().has_pose());
  const absl::StatusOr<std::vector<v1::Scan>> one = ScansToReplay(PointDrive(1), 4, nullptr);
  EXPECT_EQ(one.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(one.status().message(), "points: 1 scans; a sensor replays at least 2");
}

TEST(ReplayFrame, PlaysForwardsThenBackwards) {
  const std::vector<v1::Scan> scans = *ScansToReplay(PointDrive(4), 4, nullptr);
  std::vector<float> xs;
  xs.reserve(10);
  for (int k = 0; k < 10; ++k) xs.push_back(FirstX(ReplayFrame(scans, k)));
  EXPECT_EQ(xs, (std::vector<float>{0, 1, 2, 3, 2, 1, 0, 1, 2, 3}));
}

TEST(LoadSequences, NeedsADatasetAndReportsOneThatCannotBeOpened) {
  LoadOptions o;
  EXPECT_EQ(LoadSequences(o).status().message(), "--dataset is required");
  o.dataset = ",,";
  EXPECT_EQ(LoadSequences(o).status().message(), "--dataset is required");
  o.dataset = ::testing::TempDir() + "/no-such-drive";
  EXPECT_FALSE(LoadSequences(o).ok());
}

}  // namespace
}  // namespace lidarcast::client
