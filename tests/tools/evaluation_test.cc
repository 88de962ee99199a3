// lidarcast-eval's phases: the sizes it runs at, the drives and windows, the window evaluator,
// the tables and the report.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "lidarcast/evaluation/eval_drives.h"
#include "lidarcast/evaluation/eval_report.h"
#include "lidarcast/evaluation/eval_setup.h"
#include "lidarcast/evaluation/eval_tables.h"
#include "lidarcast/evaluation/window_evaluator.h"
#include "lidarcast/io/kitti_io.h"
#include "synthetic_scan.h"
#include "test_paths.h"

namespace lidarcast {
namespace {

SensorConfig SmallSensor() {
  SensorConfig s = *SensorPreset("hdl64e");
  s.name = "hdl64e-16x256";
  s.height = 16;
  s.width = 256;
  return s;
}

// `frames` scans of one scene; poses (identity, or 1 m per scan forward) when asked.
ListedDrive SyntheticDrive(const SensorConfig& sensor, int frames, bool with_poses,
                           double metres_per_scan = 0) {
  testing::SyntheticScanOptions o;
  o.azimuth_steps = 400;
  o.dropout = 0;
  o.noise_m = 0;
  const PointCloud scan = testing::SyntheticScan(sensor, o);
  std::vector<Pose> poses;
  std::vector<int64_t> stamps;
  for (int f = 0; f < frames; ++f) {
    if (with_poses) {
      Pose p = Pose::Identity();
      p.translation().x() = metres_per_scan * f;
      poses.push_back(p);
    }
    stamps.push_back(int64_t{50'000} * f);
  }
  RecordedDrive drive(
      "synthetic", frames, [scan](int) -> absl::StatusOr<PointCloud> { return scan; }, poses,
      stamps);
  return ListedDrive{"synthetic", "root", "synthetic", std::move(drive)};
}

absl::StatusOr<EvalSetup> BaselinesAt(const SensorConfig& sensor, EvalOptions* options) {
  options->sensor = sensor;
  options->future = 3;
  return LoadModelAndSensors(*options);
}

TEST(EvalSetup, TruthIsAtTheModelsSizeOrItsPresetsFullSize) {
  const SensorConfig small = SmallSensor();
  absl::StatusOr<SensorConfig> model = TruthSensor(small, "model");
  ASSERT_TRUE(model.ok());
  EXPECT_EQ(model->height, 16);
  absl::StatusOr<SensorConfig> full = TruthSensor(small, "full");
  ASSERT_TRUE(full.ok()) << full.status();
  EXPECT_EQ(full->height, 64);
  EXPECT_EQ(full->width, 2048);
  EXPECT_EQ(full->max_range_m, small.max_range_m);

  EXPECT_EQ(TruthSensor(small, "half").status().code(), absl::StatusCode::kInvalidArgument);
  SensorConfig own = small;
  own.name = "my-sensor";
  const absl::Status not_preset = TruthSensor(own, "full").status();
  EXPECT_EQ(not_preset.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(not_preset.message().find("'my-sensor' is not a preset"), std::string::npos);
}

TEST(EvalSetup, RejectsAnOdometryItDoesNotKnow) {
  EvalOptions o;
  EXPECT_TRUE(ValidateEvalOptions(o).ok());
  o.odometry = "gps";
  const absl::Status s = ValidateEvalOptions(o);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("got 'gps'"), std::string::npos);
}

TEST(EvalDrives, PeriodIsTheMedianGapBetweenScans) {
  auto drive = [](std::vector<int64_t> stamps) {
    const int n = static_cast<int>(stamps.size());
    return RecordedDrive(
        "d", n, [](int) -> absl::StatusOr<PointCloud> { return PointCloud{}; }, {},
        std::move(stamps));
  };
  EXPECT_DOUBLE_EQ(DrivePeriod(drive({0, 100'000, 200'000, 350'000})), 0.1);
  EXPECT_DOUBLE_EQ(DrivePeriod(drive({0, 50'000, 100'000})), 0.05);
  EXPECT_DOUBLE_EQ(DrivePeriod(drive({})), 0.1);
  EXPECT_DOUBLE_EQ(DrivePeriod(drive({7, 7, 7})), 0.1);
}

TEST(EvalDrives, EveryCompleteWindowOfEveryDrive) {
  EvalOptions options;
  absl::StatusOr<EvalSetup> setup = BaselinesAt(SmallSensor(), &options);
  ASSERT_TRUE(setup.ok()) << setup.status();
  EvalDrives drives;
  // 5 past + 3 future frames: 12 frames make 5 windows, 7 frames none.
  ASSERT_TRUE(AddEvalDrive(options, *setup, SyntheticDrive(setup->sensor, 12, true), &drives).ok());
  ASSERT_TRUE(AddEvalDrive(options, *setup, SyntheticDrive(setup->sensor, 7, false), &drives).ok());
  ASSERT_EQ(drives.data.size(), 2u);
  EXPECT_EQ(drives.windows.size(), 5u);
  EXPECT_EQ(drives.windows.back(), std::make_pair(size_t{0}, 4));
  EXPECT_EQ(drives.split_name, "synthetic, synthetic");
  EXPECT_DOUBLE_EQ(drives.data[0].period_s, 0.05);
  // The posed drive keeps its poses; the other is placed by its own scans' odometry.
  EXPECT_EQ(drives.data[0].poses.size(), 12u);
  EXPECT_EQ(drives.data[1].poses.size(), 7u);
  EXPECT_EQ(drives.odometry_scans, 7);
  EXPECT_EQ(drives.data[0].truth_ranges.size(), 12u);
  EXPECT_TRUE(drives.data[0].ranges.empty());  // no model: no model-size images
}

class EvaluationTest : public testing::TempDirTest {};

TEST_F(EvaluationTest, ASplitWithoutACompleteWindowIsRefused) {
  EvalOptions options;
  options.dataset = dir().string();
  absl::StatusOr<EvalSetup> setup = BaselinesAt(SmallSensor(), &options);
  ASSERT_TRUE(setup.ok());
  std::filesystem::create_directories(dir() / "velodyne");
  const PointCloud scan = testing::SyntheticScan(setup->sensor);
  for (const char* name : {"000000.bin", "000001.bin", "000002.bin"}) {
    ASSERT_TRUE(WriteKittiScan(dir() / "velodyne" / name, scan).ok());
  }
  const absl::Status s = LoadEvalDrives(options, *setup).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  EXPECT_EQ(s.message(), "the split has no complete window");
}

TEST_F(EvaluationTest, AStandingSensorsBaselinesAreExact) {
  EvalOptions options;
  options.out_dir = dir().string();
  absl::StatusOr<EvalSetup> setup = BaselinesAt(SmallSensor(), &options);
  ASSERT_TRUE(setup.ok());
  EvalDrives drives;
  ASSERT_TRUE(AddEvalDrive(options, *setup, SyntheticDrive(setup->sensor, 10, true), &drives).ok());
  WindowEvaluator evaluator(options, *setup, drives, EvaluatedBaselines(), nullptr, IcpOptions{});
  for (int64_t k = 0; k < 2; ++k) ASSERT_TRUE(evaluator.EvaluateWindow(k, 2).ok());
  const EvalResults& results = evaluator.results();
  ASSERT_EQ(results.records.size(), 2u);
  EXPECT_EQ(results.records[1].first_frame, 1);
  EXPECT_EQ(results.records[0].regime.Labels()[0], "standing");
  for (const std::string& m : EvaluatedBaselines()) {
    ASSERT_EQ(results.stats.at(m).full.size(), 3u) << m;
    for (const std::vector<double>& step : results.stats.at(m).full) {
      ASSERT_EQ(step.size(), 2u) << m;
      for (double d : step) EXPECT_NEAR(d, 0.0, 1e-6) << m;
    }
  }
  // The first window's last step, drawn for each method.
  EXPECT_TRUE(std::filesystem::exists(dir() / "bev_constant_velocity.png"));
  EXPECT_TRUE(std::filesystem::exists(dir() / "strip_identity.png"));
}

TEST_F(EvaluationTest, OnlyTheMovedBaselinesFollowAMovingSensor) {
  EvalOptions options;
  options.out_dir = dir().string();
  absl::StatusOr<EvalSetup> setup = BaselinesAt(SmallSensor(), &options);
  ASSERT_TRUE(setup.ok());
  EvalDrives drives;
  // The scene moves with the sensor (the same scan at every pose): the identity baseline is
  // right, constant velocity moves the points 0.5 m a step away from the truth.
  ASSERT_TRUE(
      AddEvalDrive(options, *setup, SyntheticDrive(setup->sensor, 8, true, 0.5), &drives).ok());
  WindowEvaluator evaluator(options, *setup, drives, EvaluatedBaselines(), nullptr, IcpOptions{});
  ASSERT_TRUE(evaluator.EvaluateWindow(0, 1).ok());
  const WindowRecord& r = evaluator.results().records[0];
  EXPECT_NEAR(r.chamfer.at("identity")[0], 0.0, 1e-6);
  EXPECT_GT(r.chamfer.at("constant_velocity")[0], 0.01);
  EXPECT_GT(r.chamfer.at("constant_velocity")[2], r.chamfer.at("constant_velocity")[0]);
  EXPECT_EQ(r.regime.Labels()[0], "cruising");
}

// A window of drive `drive`, standing (speed 0) or cruising, with these distances.
WindowRecord Record(size_t drive, std::map<std::string, std::vector<double>> chamfer,
                    double speed_mps) {
  WindowRecord r;
  r.drive = drive;
  r.chamfer = std::move(chamfer);
  r.regime.speed = speed_mps == 0 ? SpeedRegime::kStanding : SpeedRegime::kCruising;
  r.regime.speed_mps = speed_mps;
  return r;
}

TEST(EvalTables, MeansLeaveOutStepsWithoutAnAnswer) {
  const double nan = std::nan("");
  const WindowRecord a = Record(0, {{"m", {1.0, nan}}, {"n", {2.0, 4.0}}}, 0);
  const WindowRecord b = Record(0, {{"m", {3.0, 5.0}}}, 0);
  const std::map<std::string, double> means = MeansOver({&a, &b});
  EXPECT_DOUBLE_EQ(means.at("m"), 3.0);
  EXPECT_DOUBLE_EQ(means.at("n"), 3.0);
  EXPECT_DOUBLE_EQ(StdDevOf({1.0, 3.0}), std::sqrt(2.0));
  EXPECT_DOUBLE_EQ(StdDevOf({1.0}), 0.0);
  EXPECT_DOUBLE_EQ(MeanOf({}), 0.0);
}

TEST(EvalTables, TheModelAgainstTheBetterBaseline) {
  std::map<std::string, double> means = {
      {"model", 0.9}, {"constant_velocity", 1.0}, {"ray_tracing", 1.2}};
  EXPECT_NEAR(AgainstBetterBaseline(means, "model"), -10.0, 1e-9);
  means["ray_tracing"] = 0.5;
  EXPECT_NEAR(AgainstBetterBaseline(means, "model"), 80.0, 1e-9);
  means.erase("ray_tracing");
  EXPECT_TRUE(std::isnan(AgainstBetterBaseline(means, "model")));
}

TEST(EvalTables, RegimeAndDriveTablesCountTheirWindows) {
  std::vector<WindowRecord> records = {
      Record(0, {{"model", {1.0}}, {"constant_velocity", {2.0}}, {"ray_tracing", {4.0}}}, 0),
      Record(1, {{"model", {3.0}}, {"constant_velocity", {2.0}}, {"ray_tracing", {4.0}}}, 12),
      Record(1, {{"model", {3.0}}, {"constant_velocity", {2.0}}, {"ray_tracing", {4.0}}}, 12)};
  const std::vector<std::string> methods = {"model", "constant_velocity", "ray_tracing"};
  std::string md;
  const nlohmann::json regimes = AppendRegimeTable(records, methods, "model", 1, &md);
  ASSERT_EQ(regimes.size(), DrivingRegimeLabels().size());
  EXPECT_EQ(regimes[0]["regime"], "standing");
  EXPECT_EQ(regimes[0]["windows"], 1);
  EXPECT_DOUBLE_EQ(regimes[0]["model_vs_better_baseline_percent"].get<double>(), -50.0);
  EXPECT_EQ(regimes[2]["regime"], "cruising");
  EXPECT_EQ(regimes[2]["windows"], 2);
  EXPECT_DOUBLE_EQ(regimes[2]["mean"]["model"].get<double>(), 3.0);
  EXPECT_EQ(regimes[1]["windows"], 0);  // slow: none, and no means
  EXPECT_TRUE(regimes[1]["mean"].empty());
  EXPECT_NE(md.find("| standing | 1 | 1.000 | 2.000 | 4.000 | -50.0% |"), std::string::npos) << md;

  std::vector<EvalDrive> data;
  for (const char* name : {"00", "01"})
    data.push_back(
        EvalDrive{name, "root", name, RecordedDrive(name, 0, nullptr, {}, {}), {}, {}, {}, {}});
  md.clear();
  const nlohmann::json drives = AppendDriveTable(data, records, methods, 1, &md);
  ASSERT_EQ(drives.size(), 2u);
  EXPECT_EQ(drives[1]["drive"], "01");
  EXPECT_EQ(drives[1]["windows"], 2);
  EXPECT_DOUBLE_EQ(drives[1]["mean"]["model"].get<double>(), 3.0);
  EXPECT_EQ(WindowsJson(data, records).size(), 3u);
}

TEST_F(EvaluationTest, TheReportHoldsEveryMethodAndWindow) {
  EvalOptions options;
  options.out_dir = dir().string();
  absl::StatusOr<EvalSetup> setup = BaselinesAt(SmallSensor(), &options);
  ASSERT_TRUE(setup.ok());
  EvalDrives drives;
  ASSERT_TRUE(AddEvalDrive(options, *setup, SyntheticDrive(setup->sensor, 9, true), &drives).ok());
  WindowEvaluator evaluator(options, *setup, drives, EvaluatedBaselines(), nullptr, IcpOptions{});
  for (int64_t k = 0; k < 2; ++k) ASSERT_TRUE(evaluator.EvaluateWindow(k, 2).ok());
  ASSERT_TRUE(WriteEvalReport(options, *setup, drives, EvaluatedBaselines(), nullptr, 2,
                              evaluator.results())
                  .ok());
  std::ifstream in(dir() / "eval.json");
  const nlohmann::json eval = nlohmann::json::parse(in);
  EXPECT_EQ(eval["windows"], 2);
  ASSERT_EQ(eval["methods"].size(), 3u);
  EXPECT_EQ(eval["methods"][1]["method"], "constant_velocity");
  EXPECT_EQ(eval["methods"][1]["steps"].size(), 3u);
  EXPECT_EQ(eval["drives"][0]["windows"], 2);
  EXPECT_TRUE(std::filesystem::exists(dir() / "table.md"));
  std::ifstream windows(dir() / "windows.json");
  EXPECT_EQ(nlohmann::json::parse(windows).size(), 2u);
  EXPECT_EQ(ChamferBoxPlot(EvaluatedBaselines(), evaluator.results().stats, 3).width, 160 * 3 + 60);
}

}  // namespace
}  // namespace lidarcast
