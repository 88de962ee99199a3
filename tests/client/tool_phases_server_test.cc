// The phases that talk to a server, against the in-process one: the load test's senders
// (streams, unary calls, dropped streams) and lidarcast-client's stream of a drive.
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "lidarcast/client/client.h"
#include "lidarcast/client_tools/capture_period.h"
#include "lidarcast/client_tools/drive_streaming.h"
#include "lidarcast/client_tools/load_run.h"
#include "synthetic_scan.h"
#include "test_server.h"

namespace lidarcast::client {
namespace {

using testing::TestServer;

std::unique_ptr<Client> ConnectTo(const TestServer& server) {
  ClientOptions o;
  o.target = "127.0.0.1:" + std::to_string(server.port());
  o.initial_backoff = std::chrono::milliseconds(10);
  return std::move(*Client::Connect(o));
}

PointCloud Cloud(const SensorConfig& sensor, int i) {
  testing::SyntheticScanOptions o;
  o.azimuth_steps = 128;
  o.seed = i + 1;
  PointCloud c = testing::SyntheticScan(sensor, o);
  for (auto& p : c.points) p.x() -= 0.3f * i;
  return c;
}

class ToolPhasesTest : public ::testing::Test {
 protected:
  ToolPhasesTest() : client_(ConnectTo(server_)), info_(*client_->GetModelInfo()) {
    session_.set_predictor("identity");
    std::vector<v1::Scan> scans;
    for (int i = 0; i < 6; ++i) scans.push_back(MakeScan("", 0, 0, Cloud(server_.sensor(), i)));
    sequences_.push_back(scans);
  }

  // 2 sensors at 20 Hz: 16 scans each, the last 12 measured.
  LoadOptions Load(const std::string& mode) const {
    LoadOptions o;
    o.sensors = 2;
    o.rate = 20;
    o.warmup_s = 0.2;
    o.duration_s = 0.6;
    o.budget_ms = 5000;
    o.mode = mode;
    o.sensor_prefix = "t";
    return o;
  }

  absl::StatusOr<LoadRunResult> Run(const LoadOptions& options) {
    LoadRunSetup setup;
    setup.sensors = options.sensors;
    setup.session = session_;
    setup.replay = info_.past_frames() - 1;
    setup.capture_period_us = CapturePeriodUs(session_, info_);
    return RunLoad(options, client_.get(), sequences_, setup);
  }

  TestServer server_;
  std::unique_ptr<Client> client_;
  const v1::ModelInfo info_;
  v1::SessionOptions session_;
  std::vector<std::vector<v1::Scan>> sequences_;
};

TEST_F(ToolPhasesTest, EveryScanOfAStreamRunIsAnsweredAndTallied) {
  absl::StatusOr<LoadRunResult> run = Run(Load("stream"));
  ASSERT_TRUE(run.ok()) << run.status();
  const nlohmann::json& r = run->report;
  EXPECT_EQ(r["mode"], "stream");
  EXPECT_EQ(r["sent"], 32);
  EXPECT_EQ(r["answered"], 32);
  EXPECT_EQ(r["unanswered"], 0);
  EXPECT_TRUE(r["errors"].empty()) << r["errors"];
  const int warm_ups = 2 * (info_.past_frames() - 1);
  EXPECT_EQ(r["warming_up"], warm_ups);
  EXPECT_EQ(r["predictions"], 32 - warm_ups);
  EXPECT_EQ(r["latency"]["count"], 24);
  EXPECT_DOUBLE_EQ(r["achieved_predictions_per_s"].get<double>(), 40);
  EXPECT_EQ(r["per_sensor"][1]["sensor"], "t-1");
  EXPECT_EQ(run->samples.size(), 32u);
  EXPECT_TRUE(run->held);
}

TEST_F(ToolPhasesTest, UnaryCallsAreAnsweredAndTheModeIsChecked) {
  absl::StatusOr<LoadRunResult> run = Run(Load("unary"));
  ASSERT_TRUE(run.ok()) << run.status();
  EXPECT_EQ(run->report["mode"], "unary");
  EXPECT_EQ(run->report["sent"], 32);
  EXPECT_EQ(run->report["answered"], 32);
  EXPECT_TRUE(run->report["errors"].empty()) << run->report["errors"];
  EXPECT_EQ(Run(Load("batch")).status().message(), "--mode is stream or unary");
}

TEST_F(ToolPhasesTest, DroppedStreamsCountTheirAnswersStillDueAsAbandoned) {
  LoadOptions o = Load("stream");
  o.disconnect_every_s = 0.1;
  absl::StatusOr<LoadRunResult> run = Run(o);
  ASSERT_TRUE(run.ok()) << run.status();
  const nlohmann::json& r = run->report;
  EXPECT_GT(r["disconnects"].get<int64_t>(), 0);
  EXPECT_EQ(r["sent"], 32);
  EXPECT_EQ(r["unanswered"], 0);  // each scan answered or abandoned
}

TEST_F(ToolPhasesTest, StreamingADriveAnswersAndScoresEveryScan) {
  DriveToStream drive;
  drive.frames = 8;
  for (int i = 0; i < drive.frames; ++i) drive.scans.push_back(Cloud(server_.sensor(), i));
  const RangeProjector projector = *RangeProjector::Create(SensorFromModelInfo(info_));
  ClientToolOptions options;
  options.rate = 0;  // as fast as the answers come
  options.sensor_id = "drive-0";
  absl::StatusOr<StreamedDrive> streamed =
      StreamDrive(options, client_.get(), info_, session_, drive, projector);
  ASSERT_TRUE(streamed.ok()) << streamed.status();
  EXPECT_TRUE(streamed->closed.ok()) << streamed->closed;
  const OnlineResults& r = streamed->results;
  const int warm_ups = info_.past_frames() - 1;
  EXPECT_EQ(r.answered, 8);
  EXPECT_EQ(r.warming, warm_ups);
  EXPECT_EQ(r.predictions, 8 - warm_ups);
  EXPECT_TRUE(r.errors.empty());
  ASSERT_TRUE(r.chamfer_by_step.count(1));
  EXPECT_EQ(r.chamfer_by_step.at(1).size(), 8u - warm_ups - 1);  // the last scan has no next
  for (double cd : r.chamfer_by_step.at(1)) EXPECT_GT(cd, 0);    // the scene moves

  options.dropper_for = [](uint64_t stream) -> absl::StatusOr<ScanDropper> {
    return ScanDropper(0.5, 1, 11 + stream);
  };
  absl::StatusOr<StreamedDrive> lossy =
      StreamDrive(options, client_.get(), info_, session_, drive, projector);
  ASSERT_TRUE(lossy.ok()) << lossy.status();
  EXPECT_GT(lossy->results.dropped, 0);
  EXPECT_EQ(lossy->results.answered, 8);  // dropped scans count as answered
}

}  // namespace
}  // namespace lidarcast::client
