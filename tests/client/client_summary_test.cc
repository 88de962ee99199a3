// lidarcast-client's phases around the stream: its options' checks, the drive it loads and the
// summary it reports.
#include "lidarcast/client_tools/client_summary.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "lidarcast/client_tools/capture_period.h"
#include "lidarcast/client_tools/client_tool_options.h"
#include "lidarcast/client_tools/drive_to_stream.h"

namespace lidarcast::client {
namespace {

namespace fs = std::filesystem;

TEST(ClientToolOptions, FormatIsBinOrPlyAndTheSummaryGoesBesideThePredictions) {
  ClientToolOptions o;
  EXPECT_TRUE(ValidateClientToolOptions(o).ok());
  o.format = "ply";
  EXPECT_TRUE(ValidateClientToolOptions(o).ok());
  o.format = "pcd";
  EXPECT_EQ(ValidateClientToolOptions(o).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ValidateClientToolOptions(o).message(), "--format is bin or ply");
  EXPECT_EQ(SummaryJsonPath(o), "");
  o.out = "preds";
  EXPECT_EQ(SummaryJsonPath(o), (fs::path("preds") / "client_summary.json").string());
  o.json_out = "s.json";
  EXPECT_EQ(SummaryJsonPath(o), "s.json");
}

TEST(CapturePeriodUs, TheSessionsElseTheModelsElseTenHertz) {
  v1::SessionOptions session;
  v1::ModelInfo info;
  EXPECT_EQ(CapturePeriodUs(session, info), 100000);
  info.set_period_us(50000);
  EXPECT_EQ(CapturePeriodUs(session, info), 50000);
  session.set_period_us(20000);
  EXPECT_EQ(CapturePeriodUs(session, info), 20000);
}

RecordedDrive Drive(int frames, std::vector<int64_t> stamps) {
  return RecordedDrive(
      "d", frames,
      [](int i) -> absl::StatusOr<PointCloud> {
        if (i == 7) return absl::DataLossError("frame 7 is broken");
        PointCloud c;
        c.points.emplace_back(static_cast<float>(i), 0.f, 0.f);
        return c;
      },
      std::vector<Pose>(frames, Pose::Identity()), std::move(stamps));
}

TEST(DriveToStream, LoadsTheFramesAskedForWithPosesAndTimestampsWhereAsked) {
  const RecordedDrive drive = Drive(5, {10, 20, 30, 40, 50});
  const ScanPosesOf poses = [](const RecordedDrive& d) { return d.poses(); };
  absl::StatusOr<DriveToStream> three = DriveToStreamFrom(drive, 3, true, poses);
  ASSERT_TRUE(three.ok()) << three.status();
  EXPECT_EQ(three->frames, 3);
  ASSERT_EQ(three->scans.size(), 3u);
  EXPECT_FLOAT_EQ(three->scans[2].points[0].x(), 2);
  EXPECT_EQ(three->poses.size(), 5u);
  EXPECT_EQ(ScanTimestampUs(*three, 2, 100000), 30);
  absl::StatusOr<DriveToStream> all = DriveToStreamFrom(drive, 0, false, nullptr);
  EXPECT_EQ(all->frames, 5);
  EXPECT_TRUE(all->poses.empty());
  EXPECT_TRUE(all->stamps.empty());
  EXPECT_EQ(ScanTimestampUs(*all, 4, 100000), 400000);  // the index times the period
  EXPECT_EQ(DriveToStreamFrom(drive, 99, true, nullptr)->frames, 5);
  EXPECT_EQ(DriveToStreamFrom(Drive(9, {}), 0, true, nullptr).status().message(),
            "frame 7 is broken");
}

TEST(ChamferTable, MeanAndStandardDeviationPerStep) {
  nlohmann::json summary;
  EXPECT_EQ(ChamferTable({}, "none", "chamfer", &summary), "");
  EXPECT_TRUE(summary.is_null());
  const std::string table = ChamferTable({{1, {1.0, 3.0}}, {2, {0.5}}},
                                         "windows of sent scans only", "chamfer", &summary);
  EXPECT_EQ(table,
            "\nwindows of sent scans only\n"
            "step      CD mean     CD std  samples\n"
            "1          2.0000     1.0000        2\n"
            "2          0.5000     0.0000        1\n");
  EXPECT_DOUBLE_EQ(summary["chamfer"]["1"]["mean_m2"].get<double>(), 2);
  EXPECT_DOUBLE_EQ(summary["chamfer"]["1"]["std_m2"].get<double>(), 1);
  EXPECT_EQ(summary["chamfer"]["2"]["samples"], 1);
}

OnlineResults SomeResults() {
  OnlineResults r;
  r.answered = 9;
  r.predictions = 5;
  r.warming = 2;
  r.dropped = 2;
  r.filled_predictions = 1;
  r.rewarms = 1;
  r.errors["14 busy"] = 1;
  r.sensor_mismatch["range"] = 3;
  for (int i = 1; i <= 10; ++i) r.latency.push_back(i * 0.01);
  return r;
}

TEST(ClientSummary, JsonAndTextSayWhatWasAnswered) {
  ClientToolOptions options;
  options.sequence = "seq/00";
  v1::SessionOptions session;
  session.set_predictor("model");
  session.set_gap_policy(v1::GAP_POLICY_FILL);
  const OnlineResults r = SomeResults();
  const nlohmann::json j = ClientSummaryJson(options, "host:1", session, 10, 1.5, r);
  EXPECT_EQ(j["target"], "host:1");
  EXPECT_EQ(j["sequence"], "seq/00");
  EXPECT_EQ(j["predictor"], "model");
  EXPECT_EQ(j["frames"], 10);
  EXPECT_EQ(j["answered"], 9);
  EXPECT_EQ(j["gap_policy"], "fill");
  EXPECT_EQ(j["errors"]["14 busy"], 1);
  EXPECT_EQ(j["sensor_mismatch"]["range"], 3);
  EXPECT_DOUBLE_EQ(j["latency"]["p50_ms"].get<double>(), 50);
  EXPECT_EQ(ClientSummaryText(session, 10, r),
            "answered 9 of 10 scans: 5 predictions, 2 warming up, 1 kinds of error\n"
            "latency  p50 50.0 ms  p99 100.0 ms  max 100.0 ms (send to answer)\n"
            "  error x1: 14 busy\n"
            "  answers flagged unlike the model's sensor (range) x3: they may be wrong\n"
            "dropped 2 scans (gap policy fill): 1 predictions from filled windows, 1 warm-ups "
            "after a gap\n");
}

TEST(ClientOutcome, EveryScanNeedsItsAnswerAndItsFiles) {
  OnlineResults r = SomeResults();
  EXPECT_EQ(ClientOutcome(9, r, absl::OkStatus()), absl::OkStatus());
  EXPECT_EQ(ClientOutcome(9, r, absl::CancelledError("x")).code(), absl::StatusCode::kCancelled);
  const absl::Status short_of_answers = ClientOutcome(12, r, absl::OkStatus());
  EXPECT_EQ(short_of_answers.code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(short_of_answers.message(), "3 scans got no answer");
  r.write_failed = true;
  EXPECT_EQ(ClientOutcome(9, r, absl::OkStatus()).message(),
            "some prediction files could not be written");
}

TEST(ReportClientSummary, WritesTheJsonBesideThePredictions) {
  const fs::path dir = fs::path(::testing::TempDir()) / "client_summary_report";
  fs::remove_all(dir);
  fs::create_directories(dir);  // as the tool does before streaming
  ClientToolOptions options;
  options.out = dir.string();
  StreamedDrive streamed;
  streamed.results = SomeResults();
  streamed.results.chamfer_by_step[1] = {0.25};
  streamed.seconds = 2;
  const absl::Status st = ReportClientSummary(options, "host:1", {}, 10, streamed);
  EXPECT_EQ(st.code(), absl::StatusCode::kDataLoss);  // 1 scan got no answer
  std::ifstream in(dir / "client_summary.json");
  ASSERT_TRUE(in.good());
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["frames"], 10);
  EXPECT_DOUBLE_EQ(j["seconds"].get<double>(), 2);
  EXPECT_DOUBLE_EQ(j["chamfer"]["1"]["mean_m2"].get<double>(), 0.25);
}

}  // namespace
}  // namespace lidarcast::client
