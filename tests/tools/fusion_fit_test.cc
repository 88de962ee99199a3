#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "lidarcast/fusion_fit/constant_velocity_fallback.h"
#include "lidarcast/fusion_fit/drive_specs.h"
#include "lidarcast/fusion_fit/fusion_drives.h"
#include "lidarcast/fusion_fit/fusion_lodo.h"
#include "lidarcast/fusion_fit/fusion_model_writer.h"
#include "lidarcast/fusion_fit/lodo_report.h"
#include "lidarcast/fusion_fit/lodo_summary.h"
#include "lidarcast/fusion_fit/served_selector.h"
#include "lidarcast/fusion_fit/train_fusion_options.h"
#include "lidarcast/network/model_file.h"
#include "lidarcast/sim/sequence_simulation.h"
#include "model_test_util.h"
#include "test_paths.h"

namespace lidarcast {
namespace {

namespace fs = std::filesystem;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---------------------------------------------------------------------------------------------
// --drives and --hidden

TEST(DriveSpecsTest, ParseDrivesReadsNamedDrives) {
  absl::StatusOr<std::vector<DriveSpec>> d = ParseDrives("a=/data/00,,b=/data/x=y,");
  ASSERT_TRUE(d.ok()) << d.status();
  ASSERT_EQ(d->size(), 2u);
  EXPECT_EQ((*d)[0].name, "a");
  EXPECT_EQ((*d)[0].dir, fs::path("/data/00"));
  EXPECT_EQ((*d)[1].name, "b");
  EXPECT_EQ((*d)[1].dir, fs::path("/data/x=y"));  // only the first '=' separates
}

TEST(DriveSpecsTest, ParseDrivesRejectsWhatIsNotTwoOrMoreNamedDrives) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"", "--drives needs at least two drives"},
      {"a=/x", "--drives needs at least two drives"},
      {"a=/x,a=/y", "--drives: 'a' twice"},
      {"a=/x,=/y", "--drives: '=/y' is not NAME=SEQUENCE_DIR"},
      {"a=/x,b=", "--drives: 'b=' is not NAME=SEQUENCE_DIR"},
      {"a=/x,b", "--drives: 'b' is not NAME=SEQUENCE_DIR"},
  };
  for (const auto& [spec, message] : cases) {
    const absl::Status s = ParseDrives(spec).status();
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << spec;
    EXPECT_EQ(s.message(), message) << spec;
  }
}

TEST(DriveSpecsTest, ParseHiddenReadsUpToSixWidths) {
  EXPECT_EQ(*ParseHidden("32,32"), (std::vector<int>{32, 32}));
  EXPECT_EQ(*ParseHidden("1,1024"), (std::vector<int>{1, 1024}));
  EXPECT_EQ(*ParseHidden("1,2,3,4,5,6"), (std::vector<int>{1, 2, 3, 4, 5, 6}));
  EXPECT_TRUE(ParseHidden("")->empty());
}

TEST(DriveSpecsTest, ParseHiddenRejectsBadWidthsAndTooManyLayers) {
  for (const char* spec : {"0", "1025", "8,x", "-3", "8.5"}) {
    const absl::Status s = ParseHidden(spec).status();
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << spec;
    EXPECT_EQ(s.message(), "--hidden: widths in [1, 1024], comma-separated") << spec;
  }
  EXPECT_EQ(ParseHidden("1,2,3,4,5,6,7").status().message(), "--hidden: at most 6 layers");
}

// ---------------------------------------------------------------------------------------------
// The training settings

TEST(TrainingSettingsTest, TheFlagsDefaultsGiveTheDefaultSettings) {
  absl::StatusOr<TrainingSettings> t = TrainingSettingsFrom(TrainFusionOptions{});
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->examples.past_frames, 5);
  EXPECT_EQ(t->examples.future_frames, 5);
  EXPECT_EQ(t->examples.max_windows, 8);
  EXPECT_EQ(t->examples.pixels_per_step, 8192);
  EXPECT_EQ(t->examples.max_distance_m, 4.0f);
  EXPECT_EQ(t->examples.empty_cost_m2, 1.0f);
  EXPECT_EQ(t->examples.seed, 1u);
  EXPECT_EQ(t->selector.hidden, (std::vector<int>{32, 32}));
  EXPECT_EQ(t->selector.iterations, 600);
  EXPECT_EQ(t->selector.batch, 8192);
  EXPECT_EQ(t->selector.learning_rate, 3e-3);
  EXPECT_EQ(t->cv_steps, 0);
  EXPECT_EQ(t->cv_below, 0.0f);
}

TEST(TrainingSettingsTest, ConstantVelocityRulesReachTheExamples) {
  TrainFusionOptions o;
  o.constant_velocity_steps = 2;
  o.constant_velocity_below = 0.3;
  o.newest_within = 2.5;
  o.full_choice_weight = 4;
  o.seed = 9;
  const TrainingSettings t = *TrainingSettingsFrom(o);
  EXPECT_EQ(t.examples.newest_within_m, 2.5f);
  FusionSelector selector;
  ApplySelectorRules(t, &selector);
  EXPECT_EQ(selector.constant_velocity_steps, 2);
  EXPECT_EQ(selector.constant_velocity_below_m, 0.3f);
  EXPECT_EQ(selector.newest_within_m, 2.5f);
  EXPECT_EQ(t.cv_steps, 2);
  EXPECT_EQ(t.cv_below, 0.3f);
  EXPECT_EQ(t.examples.constant_velocity_steps, 2);
  EXPECT_EQ(t.examples.constant_velocity_below_m, 0.3f);
  EXPECT_EQ(t.examples.full_choice_weight, 4);
  EXPECT_EQ(t.examples.seed, 9u);
  EXPECT_EQ(t.selector.seed, 9u);
}

TEST(TrainingSettingsTest, OutOfRangeValuesAreRefusedNamingTheFlag) {
  struct Case {
    void (*change)(TrainFusionOptions&);
    std::string flag;
  };
  const std::vector<Case> cases = {
      {[](TrainFusionOptions& o) { o.pixels_per_step = 0; }, "--pixels_per_step"},
      {[](TrainFusionOptions& o) { o.max_distance = 0; }, "--max_distance"},
      {[](TrainFusionOptions& o) { o.lodo_windows = -1; }, "--lodo_windows"},
      {[](TrainFusionOptions& o) { o.hidden = "0"; }, "--hidden"},
      {[](TrainFusionOptions& o) { o.constant_velocity_steps = 65; }, "--constant_velocity_steps"},
      {[](TrainFusionOptions& o) { o.constant_velocity_below = 10.5; },
       "--constant_velocity_below"},
      {[](TrainFusionOptions& o) { o.full_choice_weight = 65; }, "--full_choice_weight"},
      {[](TrainFusionOptions& o) { o.newest_within = -1; }, "--newest_within"},
      {[](TrainFusionOptions& o) { o.iterations = 0; }, "--iterations"},
      {[](TrainFusionOptions& o) { o.empty_cost = 0; }, "--empty_cost"},
  };
  for (const Case& c : cases) {
    TrainFusionOptions o;
    c.change(o);
    const absl::Status s = TrainingSettingsFrom(o).status();
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << c.flag;
    EXPECT_NE(s.message().find(c.flag), std::string::npos) << s.message();
  }
}

// ---------------------------------------------------------------------------------------------
// Summaries, the fallback decision and the report, on windows made by hand

// A window whose every step has these Chamfer distances (fusion, constant velocity, ray tracing).
FusionWindowResult Window(double fusion, double cv, double rt, bool posed, int first_frame = 0) {
  FusionWindowResult w;
  w.first_frame = first_frame;
  w.with_poses = posed;
  w.chamfer[0].assign(kFusionFutureFrames, fusion);
  w.chamfer[1].assign(kFusionFutureFrames, cv);
  w.chamfer[2].assign(kFusionFutureFrames, rt);
  return w;
}

void Add(const std::string& drive, bool posed, const std::vector<FusionWindowResult>& windows,
         LodoResults* lodo) {
  lodo->rows.push_back(Summarize(drive, posed, windows));
  std::vector<FusionWindowResult>& pooled = lodo->pooled[posed ? 1 : 0];
  pooled.insert(pooled.end(), windows.begin(), windows.end());
  for (const FusionWindowResult& w : windows) {
    lodo->windows.push_back({{"drive", drive}, {"first_frame", w.first_frame}});
  }
}

TEST(LodoSummaryTest, MeansSkipWhatIsNotFinite) {
  EXPECT_EQ(FiniteMean({}), 0.0);
  EXPECT_EQ(FiniteMean({kNaN}), 0.0);
  EXPECT_DOUBLE_EQ(FiniteMean({1.0, kNaN, 3.0, std::numeric_limits<double>::infinity()}), 2.0);
}

TEST(LodoSummaryTest, SummarizeAveragesPerStepAndOverAllSteps) {
  FusionWindowResult a = Window(1, 2, 3, true);
  FusionWindowResult b = Window(3, 4, 5, true);
  a.chamfer[0][4] = 11;
  b.chamfer[2][0] = kNaN;  // ray tracing predicted nothing there
  const DriveSummary s = Summarize("d", true, {a, b});
  EXPECT_EQ(s.drive, "d");
  EXPECT_TRUE(s.with_poses);
  EXPECT_EQ(s.windows, 2);
  EXPECT_DOUBLE_EQ(s.step_mean[0][0], 2.0);
  EXPECT_DOUBLE_EQ(s.step_mean[0][4], 7.0);
  EXPECT_DOUBLE_EQ(s.mean[0], (8 * 2.0 + 14) / 10);
  EXPECT_DOUBLE_EQ(s.step_mean[1][2], 3.0);
  EXPECT_DOUBLE_EQ(s.step_mean[2][0], 3.0);
  EXPECT_DOUBLE_EQ(s.mean[2], (5 * 3.0 + 4 * 5.0) / 9);
}

TEST(ConstantVelocityFallbackTest, FallsBackWhereConstantVelocityBeatsTheSelector) {
  LodoResults lodo;
  Add("a", true, {Window(2, 1, 3, true)}, &lodo);    // constant velocity wins with poses
  Add("a", false, {Window(1, 2, 3, false)}, &lodo);  // the selector wins by ICP
  EXPECT_EQ(WhereConstantVelocityWins(lodo), "2.000 against 1.000 with poses");
  TrainingSettings served;
  served.cv_below = 0.3f;
  nlohmann::json report;
  const std::string md = FallBackWhereConstantVelocityWins(lodo, &served, &report);
  EXPECT_EQ(served.cv_below, kMaxConstantVelocityBelowM);
  EXPECT_EQ(report["fallback_to_constant_velocity"], true);
  EXPECT_NE(md.find("**The model written answers with constant velocity alone** (every window "
                    "slower than 10 m a frame)"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("(2.000 against 1.000 with poses)"), std::string::npos) << md;
}

TEST(ConstantVelocityFallbackTest, NamesEveryMotionSourceWhereConstantVelocityWins) {
  LodoResults lodo;
  Add("a", true, {Window(2, 1, 0.5, true)}, &lodo);
  Add("a", false, {Window(3, 1.5, 9, false)}, &lodo);
  EXPECT_EQ(WhereConstantVelocityWins(lodo),
            "2.000 against 1.000 with poses, 3.000 against 1.500 by ICP");
}

TEST(ConstantVelocityFallbackTest, KeepsTheSelectorWhereItIsNotBehindConstantVelocity) {
  // Behind ray tracing but not constant velocity; tied with constant velocity by ICP.
  LodoResults lodo;
  Add("a", true, {Window(2, 3, 1, true)}, &lodo);
  Add("b", true, {Window(1, 1.5, 1, true)}, &lodo);
  Add("a", false, {Window(2, 2, 1, false)}, &lodo);
  EXPECT_EQ(WhereConstantVelocityWins(lodo), "");
  TrainingSettings served;
  served.cv_below = 0.3f;
  nlohmann::json report;
  EXPECT_EQ(FallBackWhereConstantVelocityWins(lodo, &served, &report), "");
  EXPECT_EQ(served.cv_below, 0.3f);
  EXPECT_EQ(report["fallback_to_constant_velocity"], false);
}

TEST(ConstantVelocityFallbackTest, JudgesThePooledWindowsAndSkipsAMotionSourceWithoutAny) {
  // Per drive constant velocity wins one of two, but over all windows the selector is ahead.
  LodoResults lodo;
  Add("a", false, {Window(1.1, 1, 1, false)}, &lodo);
  Add("b", false, {Window(1, 3, 1, false)}, &lodo);
  ASSERT_TRUE(lodo.pooled[1].empty());
  EXPECT_EQ(WhereConstantVelocityWins(lodo), "");
  Add("c", false, {Window(9, 1, 1, false)}, &lodo);
  EXPECT_EQ(WhereConstantVelocityWins(lodo), "3.700 against 1.667 by ICP");
}

TEST(LodoReportTest, TablesAndJsonHoldEveryDriveAndMotionSource) {
  LodoResults lodo;
  Add("a", true, {Window(1, 2, 4, true)}, &lodo);
  Add("a", false, {Window(1, 2, 4, false, 3)}, &lodo);
  Add("b", false, {Window(3, 2, 8, false)}, &lodo);
  SensorConfig sensor;
  sensor.height = 16;
  sensor.width = 128;
  nlohmann::json report = {{"drives", nlohmann::json::array()}};
  const std::string md = LodoReport(lodo, sensor, &report);
  for (const char* want : {
           "## Leave-one-drive-out, mean Chamfer distance [m^2] over steps 1-5 at 16 x 128",
           "### With the drives' poses",
           "| a | 1 | 1.000 | 2.000 | 4.000 | -50.0% |",
           "| **mean over drives** | 1 drives | 1.000 | 2.000 | 4.000 | -50.0% |",
           "### Without poses (ICP)",
           "| b | 1 | 3.000 | 2.000 | 8.000 | +50.0% |",
           "| **mean over drives** | 2 drives | 2.000 | 2.000 | 6.000 | +0.0% |",
           "| **all windows** | 2 | 2.000 | 2.000 | 6.000 | +0.0% |",
           "| fusion | 2.000 | 2.000 | 2.000 | 2.000 | 2.000 | 2.000 |",
           "Per driving regime (by ICP;",
           "| standing | 2 | 2.000 | 2.000 | 6.000 | +0.0% |",
           "| turning | 0 | - | - | - | - |",
       }) {
    EXPECT_NE(md.find(want), std::string::npos) << want << "\nin\n" << md;
  }
  EXPECT_EQ(report["with_poses"]["drives"], 1);
  EXPECT_EQ(report["with_poses"]["windows"], 1);
  EXPECT_EQ(report["icp"]["drives"], 2);
  EXPECT_EQ(report["icp"]["windows"], 2);
  ASSERT_EQ(report["icp"]["methods"].size(), 3u);
  EXPECT_EQ(report["icp"]["methods"][2]["method"], "ray_tracing");
  EXPECT_EQ(report["icp"]["methods"][2]["mean_over_windows"], 6.0);
  EXPECT_EQ(report["icp"]["methods"][2]["mean_over_drives"], 6.0);
  EXPECT_EQ(report["regimes_with_poses"].size(), DrivingRegimeLabels().size());
  EXPECT_EQ(report["regimes_icp"][0]["regime"], "standing");
  EXPECT_EQ(report["regimes_icp"][0]["windows"], 2);
  EXPECT_EQ(report["regimes_icp"][0]["fusion_vs_better_percent"], 0.0);
  ASSERT_EQ(report["drives"].size(), 3u);
  EXPECT_EQ(report["drives"][2]["drive"], "b");
  EXPECT_EQ(report["drives"][2]["with_poses"], false);
  EXPECT_EQ(report["drives"][2]["fusion"]["mean"], 3.0);
  EXPECT_EQ(report["drives"][2]["fusion"]["steps"].size(), 5u);
  EXPECT_EQ(report["windows"], lodo.windows);
}

class LodoFilesTest : public testing::TempDirTest {};

TEST_F(LodoFilesTest, WritesTheMarkdownOnlyWhenThereIsSome) {
  ASSERT_TRUE(WriteLodoFiles(dir(), "# table\n", {{"model", "m.lcm"}}).ok());
  std::ifstream md(dir() / "lodo.md");
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(md), {}), "# table\n");
  std::ifstream json(dir() / "lodo.json");
  EXPECT_EQ(nlohmann::json::parse(json)["model"], "m.lcm");
  const fs::path other = dir() / "other";
  fs::create_directories(other);
  ASSERT_TRUE(WriteLodoFiles(other, "", {{"model", "m.lcm"}}).ok());
  EXPECT_FALSE(fs::exists(other / "lodo.md"));
  EXPECT_TRUE(fs::exists(other / "lodo.json"));
}

// ---------------------------------------------------------------------------------------------
// The model file

SensorConfig TinySensor() {
  SensorConfig s = *SensorPreset("vlp16");
  s.width = 128;
  return s;
}

TEST(FusionModelWriterTest, TheRefinerDescribesTheSensorsRangeImage) {
  SensorConfig s = TinySensor();
  s.max_range_m = 100;
  NetworkConfig c = FusionRefinerConfig(s);
  EXPECT_EQ(c.prior, PriorKind::kFusion);
  EXPECT_EQ(c.past_frames, 5);
  EXPECT_EQ(c.height, 16);
  EXPECT_EQ(c.width, 128);
  EXPECT_EQ(c.column_fold, 8);
  EXPECT_EQ(c.max_range_m, 200.0f);
  s.width = 100;
  s.max_range_m = 250;
  c = FusionRefinerConfig(s);
  EXPECT_EQ(c.column_fold, 1);
  EXPECT_EQ(c.max_range_m, 250.0f);
}

TEST(FusionModelWriterTest, MetadataSaysWhereTheSelectorCameFrom) {
  TrainFusionOptions o;
  o.hidden = "8";
  o.seed = 3;
  TrainFusionOptions settings_options = o;
  settings_options.iterations = 5;
  settings_options.batch = 64;
  TrainingSettings served = *TrainingSettingsFrom(settings_options);
  served.cv_below = kMaxConstantVelocityBelowM;
  const FusionSelector selector = testing::ConstantSelector({0, 1, 0, 0});
  const std::vector<DriveSpec> specs = {{"a", "/x"}, {"b", "/y"}};
  ModelMetadata m = FusionModelMetadata(o, specs, TinySensor(), served, selector, 123);
  EXPECT_EQ(m.provenance.data, "real drives: a, b (123 sampled pixels)");
  EXPECT_EQ(m.provenance.code_version, "lidarcast-train-fusion");
  EXPECT_EQ(m.provenance.losses,
            "expected squared distance, empty pixel 1.00 m^2 + 0.00 x the frame's mean");
  EXPECT_NE(m.provenance.notes.find("selector 8, 5 Adam steps of 64 pixels, lr 0.003, seed 3; "
                                    "constant-velocity points kept in the first 0 frames, and "
                                    "alone where the newest motion is under 10.00 m"),
            std::string::npos)
      << m.provenance.notes;
  ASSERT_TRUE(m.fusion.has_value());
  EXPECT_EQ(FusionSelectorToJson(*m.fusion), FusionSelectorToJson(selector));
  o.data_note = "simulated";
  m = FusionModelMetadata(o, specs, TinySensor(), served, selector, 7);
  EXPECT_EQ(m.provenance.data, "simulated: a, b (7 sampled pixels)");
}

std::string FileBytes(const fs::path& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

class FusionModelFileTest : public testing::TempDirTest {};

TEST_F(FusionModelFileTest, TheWrittenModelLoadsBackAndAnswersWithTheSelectorsChoice) {
  FusionSelector selector = testing::ConstantSelector({0, 1, 0, 0});
  selector.constant_velocity_steps = 2;
  selector.constant_velocity_below_m = 0.3f;
  ModelMetadata m;
  m.sensor = TinySensor();
  m.network = FusionRefinerConfig(m.sensor);
  m.fusion = selector;
  m.provenance.data = "sim: a, b";
  const fs::path path = dir() / "fusion.lcm";
  ASSERT_TRUE(WriteFusionModel(m, 1, path.string()).ok());
  absl::StatusOr<LoadedModel> loaded = LoadModel(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->metadata.network.prior, PriorKind::kFusion);
  EXPECT_EQ(loaded->metadata.sensor.height, 16);
  EXPECT_EQ(loaded->metadata.sensor.width, 128);
  EXPECT_EQ(loaded->metadata.provenance.data, "sim: a, b");
  ASSERT_TRUE(loaded->metadata.fusion.has_value());
  EXPECT_EQ(loaded->metadata.fusion->constant_velocity_steps, 2);
  EXPECT_EQ(loaded->metadata.fusion->constant_velocity_below_m, 0.3f);
  EXPECT_EQ(FusionSelectorToJson(*loaded->metadata.fusion), FusionSelectorToJson(selector));
  EXPECT_EQ(loaded->net->output_layer->conv->weight.abs().max().item<float>(), 0.0f);

  // The same seed gives the same bytes; another seed other weights before the output layer.
  const fs::path again = dir() / "again.lcm", other = dir() / "other.lcm";
  ASSERT_TRUE(WriteFusionModel(m, 1, again.string()).ok());
  ASSERT_TRUE(WriteFusionModel(m, 2, other.string()).ok());
  EXPECT_EQ(FileBytes(path), FileBytes(again));
  EXPECT_NE(FileBytes(path), FileBytes(other));
}

TEST_F(FusionModelFileTest, AnUnwritablePathIsAnError) {
  ModelMetadata m;
  m.sensor = TinySensor();
  m.network = FusionRefinerConfig(m.sensor);
  m.fusion = testing::ConstantSelector({0, 1, 0, 0});
  EXPECT_FALSE(WriteFusionModel(m, 1, (dir() / "no" / "such" / "m.lcm").string()).ok());
}

// ---------------------------------------------------------------------------------------------
// Loading drives and leave-one-drive-out, on tiny simulated drives

// Three drives of 11 frames (two windows each) at 16 x 128: a and b with poses, c without.
class SimulatedDrivesTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::random_device rd;
    root_ = new fs::path(fs::temp_directory_path() /
                         ("lidarcast_fusion_fit_" + std::to_string(rd()) + std::to_string(rd())));
    sim::SimulationConfig c;
    c.town = *sim::TownPreset("town");
    c.sensor = TinySensor();
    c.lidar = sim::DefaultLidarModel(c.sensor);
    c.frames = 11;
    c.warmup_s = 4.0;
    c.threads = 2;
    for (const char* name : {"a", "b", "c"}) {
      c.seed += 1;
      ASSERT_TRUE(sim::SimulateSequence(c, *root_ / name).ok());
    }
    fs::remove(*root_ / "c" / "poses.txt");
    c.frames = 8;
    ASSERT_TRUE(sim::SimulateSequence(c, *root_ / "short").ok());
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*root_, ec);
    delete root_;
  }
  static std::vector<DriveSpec> Specs(std::vector<std::string> names) {
    std::vector<DriveSpec> specs;
    for (const std::string& n : names) specs.push_back({n, *root_ / n});
    return specs;
  }
  static TrainFusionOptions SmallOptions() {
    TrainFusionOptions o;
    o.hidden = "8";
    o.iterations = 20;
    o.batch = 256;
    o.max_windows = 2;
    o.pixels_per_step = 256;
    o.seed = 3;
    return o;
  }
  void SetUp() override {
    projector_ = std::make_unique<RangeProjector>(*RangeProjector::Create(TinySensor()));
  }
  static fs::path* root_;
  std::unique_ptr<RangeProjector> projector_;
};

fs::path* SimulatedDrivesTest::root_ = nullptr;

TEST_F(SimulatedDrivesTest, LoadsEveryDriveWithItsExamples) {
  const TrainingSettings t = *TrainingSettingsFrom(SmallOptions());
  absl::StatusOr<LoadedDrives> loaded =
      LoadDrives(Specs({"a", "b", "c"}), DriveOptions{}, *projector_, t.examples);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  ASSERT_EQ(loaded->drives.size(), 3u);
  ASSERT_EQ(loaded->examples.size(), 3u);
  EXPECT_EQ(loaded->drives[0].name, "a");
  EXPECT_EQ(loaded->drives[2].name, "c");
  EXPECT_EQ(loaded->drives[0].ranges.size(), 11u);
  EXPECT_EQ(loaded->drives[1].poses.size(), 11u);
  EXPECT_TRUE(loaded->drives[2].poses.empty());
  for (const FusionExamples& e : loaded->examples) EXPECT_GT(e.rows, 0);
}

TEST_F(SimulatedDrivesTest, ADriveShorterThanAWindowIsRefused) {
  const TrainingSettings t = *TrainingSettingsFrom(SmallOptions());
  const absl::Status s =
      LoadDrives(Specs({"a", "short"}), DriveOptions{}, *projector_, t.examples).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "drive short has fewer than 10 frames");
  EXPECT_EQ(
      LoadDrives(Specs({"a", "missing"}), DriveOptions{}, *projector_, t.examples).status().code(),
      absl::StatusCode::kNotFound);
}

TEST_F(SimulatedDrivesTest, LeaveOneDriveOutMeasuresEachDriveByEachMotionSourceItHas) {
  TrainingSettings t = *TrainingSettingsFrom(SmallOptions());
  const LoadedDrives loaded =
      *LoadDrives(Specs({"a", "b", "c"}), DriveOptions{}, *projector_, t.examples);
  absl::StatusOr<LodoResults> lodo = MeasureLeaveOneDriveOut(loaded, *projector_, t, 1);
  ASSERT_TRUE(lodo.ok()) << lodo.status();
  const std::vector<std::pair<std::string, bool>> want = {
      {"a", true}, {"a", false}, {"b", true}, {"b", false}, {"c", false}};
  ASSERT_EQ(lodo->rows.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(lodo->rows[i].drive, want[i].first) << i;
    EXPECT_EQ(lodo->rows[i].with_poses, want[i].second) << i;
    EXPECT_EQ(lodo->rows[i].windows, 1) << i;
    for (int m = 0; m < kFusionMethods; ++m) EXPECT_GT(lodo->rows[i].mean[m], 0) << i;
  }
  EXPECT_EQ(lodo->pooled[1].size(), 2u);
  EXPECT_EQ(lodo->pooled[0].size(), 3u);
  ASSERT_EQ(lodo->windows.size(), 5u);
  EXPECT_EQ(lodo->windows[4]["drive"], "c");
  EXPECT_EQ(lodo->windows[4]["with_poses"], false);
  EXPECT_EQ(lodo->windows[4]["fusion"].size(), 5u);
  for (const char* key : {"first_frame", "regime", "speed_mps", "constant_velocity"}) {
    EXPECT_TRUE(lodo->windows[0].contains(key)) << key;
  }

  // Every window: all of them measured (two per drive and motion source).
  lodo = MeasureLeaveOneDriveOut(loaded, *projector_, t, 0);
  ASSERT_TRUE(lodo.ok()) << lodo.status();
  EXPECT_EQ(lodo->pooled[1].size(), 4u);
  EXPECT_EQ(lodo->pooled[0].size(), 6u);
}

TEST_F(SimulatedDrivesTest, TheConstantVelocityRulesApplyToTheHeldOutSelectors) {
  // The examples as trained; then every window slower than 10 m a frame is answered with
  // constant velocity alone, so that fusion's distances are constant velocity's.
  TrainingSettings t = *TrainingSettingsFrom(SmallOptions());
  const LoadedDrives loaded =
      *LoadDrives(Specs({"a", "c"}), DriveOptions{}, *projector_, t.examples);
  t.cv_below = kMaxConstantVelocityBelowM;
  absl::StatusOr<LodoResults> lodo = MeasureLeaveOneDriveOut(loaded, *projector_, t, 1);
  ASSERT_TRUE(lodo.ok()) << lodo.status();
  ASSERT_EQ(lodo->rows.size(), 3u);
  for (const auto& pooled : lodo->pooled) {
    for (const FusionWindowResult& w : pooled) EXPECT_EQ(w.chamfer[0], w.chamfer[1]);
  }
  // Without the rule the selector chooses, and its distances are not constant velocity's.
  t.cv_below = 0;
  lodo = MeasureLeaveOneDriveOut(loaded, *projector_, t, 1);
  ASSERT_TRUE(lodo.ok()) << lodo.status();
  EXPECT_NE(lodo->pooled[0][0].chamfer[0], lodo->pooled[0][0].chamfer[1]);
}

TEST_F(SimulatedDrivesTest, TheServedSelectorLearnsFromEveryDriveWithTheServedRules) {
  TrainFusionOptions o = SmallOptions();
  o.constant_velocity_steps = 2;
  o.empty_cost = 0.5;
  TrainingSettings served = *TrainingSettingsFrom(o);
  absl::StatusOr<LoadedDrives> loaded =
      LoadDrives(Specs({"a", "b"}), DriveOptions{}, *projector_, served.examples);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  served.cv_below = kMaxConstantVelocityBelowM;
  absl::StatusOr<ServedSelector> s = TrainServedSelector(*loaded, served);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->training_pixels, loaded->examples[0].rows + loaded->examples[1].rows);
  EXPECT_EQ(s->selector.constant_velocity_steps, 2);
  EXPECT_EQ(s->selector.constant_velocity_below_m, kMaxConstantVelocityBelowM);
  EXPECT_EQ(s->selector.empty_cost_m2, 0.5f);
  ASSERT_EQ(s->selector.layers.size(), 2u);  // one hidden layer of 8
  EXPECT_EQ(s->selector.layers[0].outputs, 8);
  EXPECT_TRUE(s->selector.Validate().ok());
}

}  // namespace
}  // namespace lidarcast
