// The pure logic of lidarcast-ros: which scans are sent or dropped, step stamps, time jumps,
// PointCloud2 conversion both ways, the counters and the parameters' checks.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "lidarcast/ros/cloud_conversion.h"
#include "lidarcast/ros/node_params.h"
#include "lidarcast/ros/node_stats.h"
#include "lidarcast/ros/scan_admission.h"
#include "lidarcast/ros/stamps.h"
#include "lidarcast/ros/time_jump.h"

namespace lidarcast::ros_node {
namespace {

TEST(ScanAdmission, DropsTheOldestWaitingScanAndBoundsTheScansInFlight) {
  ScanAdmission<int> admission(/*max_in_flight=*/2, /*max_pending=*/1);
  EXPECT_EQ(admission.Offer(1), 0);
  EXPECT_EQ(admission.TakeToSend(), 1);
  EXPECT_EQ(admission.Offer(2), 0);
  EXPECT_EQ(admission.TakeToSend(), 2);
  // Two in flight: nothing more is sent, and each new scan pushes out the waiting one.
  EXPECT_EQ(admission.Offer(3), 0);
  EXPECT_FALSE(admission.CanSend());
  EXPECT_EQ(admission.TakeToSend(), std::nullopt);
  EXPECT_EQ(admission.Offer(4), 1);
  EXPECT_EQ(admission.Offer(5), 1);
  EXPECT_EQ(admission.pending(), 1);
  EXPECT_EQ(admission.in_flight(), 2);
  EXPECT_EQ(admission.dropped(), 2);
  admission.Answered();
  EXPECT_EQ(admission.TakeToSend(), 5);  // the newest
  EXPECT_EQ(admission.in_flight(), 2);
}

TEST(ScanAdmission, AScanThatCouldNotBeSentIsDroppedAndFreesItsSlot) {
  ScanAdmission<int> admission(1, 2);
  admission.Offer(1);
  admission.Offer(2);
  ASSERT_EQ(admission.TakeToSend(), 1);
  EXPECT_FALSE(admission.CanSend());
  admission.Unsent();
  EXPECT_EQ(admission.dropped(), 1);
  EXPECT_EQ(admission.TakeToSend(), 2);
  admission.Offer(3);
  admission.Offer(4);
  EXPECT_EQ(admission.DropPending(), 2);
  EXPECT_EQ(admission.pending(), 0);
  EXPECT_EQ(admission.dropped(), 3);
}

TEST(ScanAdmission, KeepsAtLeastOneOfEach) {
  ScanAdmission<int> admission(0, 0);
  EXPECT_EQ(admission.max_in_flight(), 1);
  admission.Offer(1);
  EXPECT_EQ(admission.Offer(2), 1);
  EXPECT_EQ(admission.TakeToSend(), 2);
}

TEST(TimeJumpDetector, TellsForwardRepeatedAndBackward) {
  TimeJumpDetector d;
  EXPECT_EQ(d.Observe(1'000), StampOrder::kFirst);
  EXPECT_EQ(d.Observe(2'000), StampOrder::kForward);
  EXPECT_EQ(d.Observe(2'000), StampOrder::kRepeated);
  EXPECT_EQ(d.Observe(3'000), StampOrder::kForward);
  EXPECT_EQ(d.Observe(1'000), StampOrder::kBackward);  // a bag's loop
  EXPECT_EQ(d.Observe(2'000), StampOrder::kForward);   // measured from the new time
  EXPECT_EQ(d.last_ns(), 2'000);
  d.Reset();
  EXPECT_EQ(d.Observe(0), StampOrder::kFirst);
  EXPECT_STREQ(StampOrderName(StampOrder::kBackward), "backward");
}

TEST(Stamps, StepsAddWholePeriodsToTheScansNanoseconds) {
  const ros::Time scan(1317022451, 923456789);
  EXPECT_EQ(StampNanoseconds(scan), 1317022451923456789LL);
  EXPECT_EQ(StampMicroseconds(scan), 1317022451923456LL);
  const ros::Time step1 = StepStamp(scan, 100'000, 1);
  EXPECT_EQ(step1.sec, 1317022452u);  // across the second
  EXPECT_EQ(step1.nsec, 23456789u);
  const ros::Time step5 = StepStamp(scan, 100'000, 5);
  EXPECT_EQ(StampNanoseconds(step5) - StampNanoseconds(scan), 500'000'000);
  EXPECT_EQ(StepStamp(scan, 50'000, 3).nsec, (923456789u + 150'000'000u) % 1'000'000'000u);
}

void AddField(sensor_msgs::PointCloud2* m, const char* name, uint32_t offset, uint8_t type) {
  sensor_msgs::PointField f;
  f.name = name;
  f.offset = offset;
  f.datatype = type;
  f.count = 1;
  m->fields.push_back(f);
}

// Velodyne's driver layout: x y z intensity (float32) ring (uint16) time (float32), 22 bytes.
sensor_msgs::PointCloud2 VelodyneCloud(const std::vector<std::array<float, 4>>& points) {
  sensor_msgs::PointCloud2 m;
  m.header.frame_id = "velodyne";
  m.height = 1;
  m.width = static_cast<uint32_t>(points.size());
  AddField(&m, "x", 0, sensor_msgs::PointField::FLOAT32);
  AddField(&m, "y", 4, sensor_msgs::PointField::FLOAT32);
  AddField(&m, "z", 8, sensor_msgs::PointField::FLOAT32);
  AddField(&m, "intensity", 12, sensor_msgs::PointField::FLOAT32);
  AddField(&m, "ring", 16, sensor_msgs::PointField::UINT16);
  AddField(&m, "time", 18, sensor_msgs::PointField::FLOAT32);
  m.point_step = 22;
  m.row_step = m.point_step * m.width;
  m.data.assign(m.row_step, 0);
  for (size_t i = 0; i < points.size(); ++i) {
    std::memcpy(m.data.data() + i * m.point_step, points[i].data(), 16);
  }
  return m;
}

TEST(CloudConversion, ReadsFieldsByNameAndLeavesOutNaNsAndNoReturns) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const auto decoded = CloudFromPointCloud2(
      VelodyneCloud({{1, 2, 3, 10}, {nan, 0, 0, 0}, {0, 0, 0, 5}, {4, 5, 6, 20}}));
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  ASSERT_EQ(decoded->cloud.size(), 2u);
  EXPECT_EQ(decoded->left_out, 2u);
  EXPECT_EQ(decoded->cloud.points[1], Eigen::Vector3f(4, 5, 6));
  ASSERT_TRUE(decoded->cloud.has_intensity());
  EXPECT_EQ(decoded->cloud.intensity[1], 20);
}

TEST(CloudConversion, ReadsABigEndianLayoutWithPaddingInAnyOrder) {
  // Ouster's order: z, then x and y after padding, doubles, big endian, 2 rows.
  sensor_msgs::PointCloud2 m;
  m.height = 2;
  m.width = 1;
  m.is_bigendian = true;
  AddField(&m, "z", 0, sensor_msgs::PointField::FLOAT64);
  AddField(&m, "x", 16, sensor_msgs::PointField::FLOAT64);
  AddField(&m, "y", 24, sensor_msgs::PointField::FLOAT64);
  m.point_step = 32;
  m.row_step = 40;  // rows padded too
  m.data.assign(80, 0);
  const auto put = [&](size_t at, double v) {
    uint8_t bytes[8];
    std::memcpy(bytes, &v, 8);
    for (int i = 0; i < 8; ++i) m.data[at + i] = bytes[7 - i];
  };
  put(0, -1.5), put(16, 7), put(24, 8);
  put(40, 2.5), put(56, 9), put(64, 10);
  const auto decoded = CloudFromPointCloud2(m);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  ASSERT_EQ(decoded->cloud.size(), 2u);
  EXPECT_EQ(decoded->cloud.points[0], Eigen::Vector3f(7, 8, -1.5));
  EXPECT_EQ(decoded->cloud.points[1], Eigen::Vector3f(9, 10, 2.5));
  EXPECT_FALSE(decoded->cloud.has_intensity());
}

TEST(CloudConversion, RefusesMalformedClouds) {
  const sensor_msgs::PointCloud2 good = VelodyneCloud({{1, 2, 3, 4}, {5, 6, 7, 8}});
  auto cut = good;
  cut.data.resize(cut.data.size() - 1);
  auto no_x = good;
  no_x.fields.erase(no_x.fields.begin());
  auto bad_type = good;
  bad_type.fields[1].datatype = 9;
  auto short_rows = good;
  short_rows.row_step = 10;
  auto beyond = good;
  beyond.fields[5].offset = 20;  // a float32 at 20 of a 22-byte point
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const auto all_nan = VelodyneCloud({{nan, nan, nan, 0}});
  auto empty = good;
  empty.width = 0;
  empty.row_step = 0;
  empty.data.clear();
  for (const auto& [name, msg] : {std::pair{"cut", cut},
                                  {"no_x", no_x},
                                  {"bad_type", bad_type},
                                  {"short_rows", short_rows},
                                  {"beyond", beyond},
                                  {"all_nan", all_nan},
                                  {"empty", empty}}) {
    const auto decoded = CloudFromPointCloud2(msg);
    EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument) << name;
    EXPECT_FALSE(decoded.status().message().empty()) << name;
  }
}

TEST(CloudConversion, WritesCloudsThatReadBack) {
  PointCloud cloud;
  cloud.points = {{1, 2, 3}, {-4, 5.5f, 6}};
  std_msgs::Header header;
  header.frame_id = "velodyne";
  header.stamp = ros::Time(5, 6);
  const sensor_msgs::PointCloud2 msg = PointCloud2FromCloud(cloud, header);
  EXPECT_EQ(msg.header.frame_id, "velodyne");
  EXPECT_EQ(msg.header.stamp, ros::Time(5, 6));
  EXPECT_EQ(msg.width, 2u);
  EXPECT_EQ(msg.data.size(), 24u);
  const auto back = CloudFromPointCloud2(msg);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->cloud.points, cloud.points);
}

TEST(CloudConversion, TheCloudOfAllStepsNumbersEachPointsStep) {
  std::vector<PointCloud> steps(3);
  steps[0].points = {{1, 0, 0}};
  steps[2].points = {{3, 0, 0}, {3, 1, 0}};  // step 2 predicted nothing
  const sensor_msgs::PointCloud2 msg = PointCloud2FromSteps(steps, std_msgs::Header());
  ASSERT_EQ(msg.width, 3u);
  ASSERT_EQ(msg.fields.size(), 4u);
  EXPECT_EQ(msg.fields[3].name, "step");
  EXPECT_EQ(msg.fields[3].datatype, sensor_msgs::PointField::UINT16);
  std::vector<uint16_t> numbers;
  for (uint32_t i = 0; i < msg.width; ++i) {
    uint16_t step;
    std::memcpy(&step, msg.data.data() + i * msg.point_step + msg.fields[3].offset, 2);
    numbers.push_back(step);
  }
  EXPECT_EQ(numbers, (std::vector<uint16_t>{1, 3, 3}));
  const auto back = CloudFromPointCloud2(msg);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->cloud.points[2], Eigen::Vector3f(3, 1, 0));
}

TEST(NodeStats, CountsAReconnectOnlyWhenUpAfterDownAndReportsIt) {
  NodeStats stats;
  EXPECT_TRUE(stats.SetConnection(Connection::kUp, ""));
  EXPECT_FALSE(stats.SetConnection(Connection::kUp, ""));
  EXPECT_EQ(stats.counters().reconnects, 0);
  EXPECT_TRUE(stats.SetConnection(Connection::kDown, "connection refused"));
  EXPECT_FALSE(stats.SetConnection(Connection::kDown, "still refused"));
  auto report = stats.TakeReport("lidarcast_ros", "velodyne");
  EXPECT_EQ(report.level, diagnostic_msgs::DiagnosticStatus::ERROR);
  EXPECT_NE(report.message.find("still refused"), std::string::npos);
  EXPECT_TRUE(stats.SetConnection(Connection::kUp, ""));
  EXPECT_EQ(stats.counters().reconnects, 1);
  stats.Update([](NodeCounters& c) { c.scans_dropped += 3; });
  stats.AddLatency(10);
  stats.AddLatency(30);
  report = stats.TakeReport("lidarcast_ros", "velodyne");
  EXPECT_EQ(report.level, diagnostic_msgs::DiagnosticStatus::WARN);
  std::map<std::string, std::string> values;
  for (const auto& kv : report.values) values[kv.key] = kv.value;
  EXPECT_EQ(values["scans_dropped"], "3");
  EXPECT_EQ(values["reconnects"], "1");
  EXPECT_EQ(values["latency_count"], "2");
  EXPECT_EQ(values["latency_mean_ms"], "20.0");
  // A new period: no latencies, no new drops.
  report = stats.TakeReport("lidarcast_ros", "velodyne");
  EXPECT_EQ(report.level, diagnostic_msgs::DiagnosticStatus::OK);
}

TEST(NodeStats, SummarizesLatencies) {
  const LatencySummary s = Summarize({5, 1, 3, 2, 4});
  EXPECT_EQ(s.count, 5);
  EXPECT_DOUBLE_EQ(s.mean_ms, 3);
  EXPECT_DOUBLE_EQ(s.p50_ms, 3);
  EXPECT_DOUBLE_EQ(s.max_ms, 5);
  EXPECT_EQ(Summarize({}).count, 0);
}

TEST(NodeParams, DefaultsAreValidAndBadValuesNamed) {
  EXPECT_TRUE(ValidateNodeParams(NodeParams()).ok());
  const auto refused = [](auto edit) {
    NodeParams p;
    edit(p);
    return std::string(ValidateNodeParams(p).message());
  };
  EXPECT_NE(refused([](NodeParams& p) { p.encoding = "png"; }).find("~encoding"),
            std::string::npos);
  EXPECT_NE(refused([](NodeParams& p) { p.max_in_flight = 0; }).find("~max_in_flight"),
            std::string::npos);
  EXPECT_NE(refused([](NodeParams& p) { p.period_us = 5; }).find("~period_us"), std::string::npos);
  EXPECT_NE(refused([](NodeParams& p) { p.pose_source = "gps"; }).find("~pose_source"),
            std::string::npos);
  EXPECT_NE(refused([](NodeParams& p) { p.reconnect_max_backoff_s = 0.1; }).find("backoff"),
            std::string::npos);
  EXPECT_NE(ParameterHelp().find("~max_in_flight"), std::string::npos);
}

TEST(NodeParams, SessionOptionsFollowTheParameters) {
  NodeParams p;
  p.encoding = "range";
  p.gap_policy = "rewarm";
  p.latest_wins = false;
  p.period_us = 50'000;
  p.predictor = "ray_tracing";
  const v1::SessionOptions s = SessionOptionsFromParams(p);
  EXPECT_EQ(s.prediction_encoding(), v1::PREDICTION_ENCODING_RANGE_IMAGE_U16);
  EXPECT_EQ(s.gap_policy(), v1::GAP_POLICY_REWARM);
  EXPECT_FALSE(s.latest_wins());
  EXPECT_EQ(s.period_us(), 50'000);
  EXPECT_EQ(s.predictor(), "ray_tracing");
  const auto options = ClientOptionsFromParams(p);
  ASSERT_TRUE(options.ok());
  EXPECT_EQ(options->target, "localhost:50051");
  EXPECT_FALSE(options->tls);
  p.auth_token_file = "/nonexistent/token";
  EXPECT_FALSE(ClientOptionsFromParams(p).ok());
}

}  // namespace
}  // namespace lidarcast::ros_node
