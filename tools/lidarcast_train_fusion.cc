// lidarcast-train-fusion: trains a fusion model (PriorKind::kFusion) on real drives: a small
// per-pixel network that chooses, for every pixel of every predicted frame, among the constant-
// velocity point, the ray-tracing point and the newest scan's point, or leaves it empty. It
// measures the choice leave-one-drive-out against both baselines (with the drives' poses and
// with ICP), then trains on every drive and writes the model file.
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <nlohmann/json.hpp>

#include "absl/flags/flag.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "lidarcast/base/file_util.h"
#include "lidarcast/base/parallel_for.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/drive_flags.h"
#include "lidarcast/cli/json_output.h"
#include "lidarcast/cli/progress_bar.h"
#include "lidarcast/cli/sensor_flags.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/geometry/driving_regime.h"
#include "lidarcast/network/model_file.h"
#include "lidarcast/train/fusion_training.h"

ABSL_FLAG(std::string, drives, "",
          "Drives, comma-separated NAME=DRIVE: a KITTI sequence folder (velodyne/; poses.txt and "
          "calib.txt are used where present), a folder of PCD or PLY files or a ROS bag (--topic, "
          "--pose_topic). Required.");
ABSL_FLAG(std::string, out, "fusion.lcm", "Model file written after training on every drive");
ABSL_FLAG(std::string, out_dir, "fusion-out", "Leave-one-drive-out table (Markdown) and JSON");
ABSL_FLAG(bool, lodo, true, "Measure leave-one-drive-out first (one selector per held-out drive)");
ABSL_FLAG(std::string, hidden, "32,32", "Hidden layer widths of the selector");
ABSL_FLAG(int, iterations, 600, "Adam steps");
ABSL_FLAG(int, batch, 8192, "Pixels per step");
ABSL_FLAG(double, lr, 3e-3, "Adam's learning rate");
ABSL_FLAG(double, empty_cost, 1.0,
          "Squared distance (m^2) charged for an empty pixel: a pixel is filled where the chosen "
          "point is expected closer than its square root to the truth");
ABSL_FLAG(double, empty_cost_relative, 0.0,
          "Added to --empty_cost: this times the mean squared distance of the best candidate over "
          "the window's sampled pixels of that predicted frame");
ABSL_FLAG(int, lodo_windows, 0,
          "Leave-one-drive-out: measure at most this many windows per drive (0: all)");
ABSL_FLAG(double, max_distance, 4.0, "A candidate's distance to the truth is capped here (m)");
ABSL_FLAG(int, max_windows, 8, "Training windows per drive and motion source, spread evenly");
ABSL_FLAG(int, pixels_per_step, 8192, "Training pixels sampled per window and predicted frame");
ABSL_FLAG(int, constant_velocity_steps, 0,
          "The first this many predicted frames keep every constant-velocity point; the selector "
          "chooses only where there is none (0: everywhere). Applied in the leave-one-drive-out "
          "measurement and stored in the model");
ABSL_FLAG(double, constant_velocity_below, 0,
          "A window whose newest frame-to-frame motion is shorter than this (m; 0.3 is 3 m/s at "
          "10 Hz) is answered with constant velocity's points alone (0: never). Applied in the "
          "leave-one-drive-out measurement and stored in the model");
ABSL_FLAG(int, full_choice_weight, 1,
          "With --constant_velocity_steps: the frames where the selector chooses every pixel "
          "sample this many times --pixels_per_step pixels (the frames before sample only the "
          "pixels without a constant-velocity point, which is all the selector decides there)");
ABSL_FLAG(bool, fallback, true,
          "When constant velocity beats the selector leave-one-drive-out (with poses or by ICP), "
          "the model written answers every window slower than 10 m a frame with constant "
          "velocity alone");
ABSL_FLAG(int, seed, 1, "Seed of the pixel sampling and of the network's initialisation");
ABSL_FLAG(std::string, data_note, "", "What the drives are (the model's provenance)");

namespace lidarcast {
namespace {

namespace fs = std::filesystem;
constexpr int kPast = 5, kFuture = 5;

struct DriveSpec {
  std::string name;
  fs::path dir;
};

absl::StatusOr<std::vector<DriveSpec>> ParseDrives(const std::string& spec) {
  std::vector<DriveSpec> out;
  for (absl::string_view item : absl::StrSplit(spec, ',', absl::SkipEmpty())) {
    std::pair<std::string, std::string> kv = absl::StrSplit(item, absl::MaxSplits('=', 1));
    if (kv.first.empty() || kv.second.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("--drives: '", item, "' is not NAME=SEQUENCE_DIR"));
    }
    for (const DriveSpec& d : out) {
      if (d.name == kv.first)
        return absl::InvalidArgumentError(absl::StrCat("--drives: '", d.name, "' twice"));
    }
    out.push_back({kv.first, kv.second});
  }
  if (out.size() < 2) return absl::InvalidArgumentError("--drives needs at least two drives");
  return out;
}

absl::StatusOr<std::vector<int>> ParseHidden(const std::string& spec) {
  std::vector<int> out;
  for (absl::string_view s : absl::StrSplit(spec, ',', absl::SkipEmpty())) {
    int v = 0;
    if (!absl::SimpleAtoi(s, &v) || v < 1 || v > 1024)
      return absl::InvalidArgumentError("--hidden: widths in [1, 1024], comma-separated");
    out.push_back(v);
  }
  if (out.size() > 6) return absl::InvalidArgumentError("--hidden: at most 6 layers");
  return out;
}

// Over the finite values (a method that predicted nothing has no distance).
double Mean(const std::vector<double>& v) {
  double s = 0;
  int n = 0;
  for (double x : v) {
    if (std::isfinite(x)) s += x, ++n;
  }
  return n == 0 ? 0 : s / n;
}

// The refinement stage of the model file: a small TCNet whose output layer is zero, so that the
// model's answer is exactly the selector's choice (fused_predictor.h).
NetworkConfig RefinerConfig(const SensorConfig& sensor) {
  NetworkConfig c;
  c.past_frames = kPast;
  c.height = sensor.height;
  c.width = sensor.width;
  c.channels = {4, 8};
  c.skip_channels = {};
  c.temporal_kernels = {1};
  c.column_fold = sensor.width % 32 == 0 ? 8 : 1;
  c.min_range_m = 0.5f;
  c.max_range_m = static_cast<float>(std::max(200.0, sensor.max_range_m));
  c.prior = PriorKind::kFusion;
  return c;
}

// Per drive and motion source: mean Chamfer distance per method and step over its windows.
struct DriveSummary {
  std::string drive;
  bool with_poses = false;
  int windows = 0;
  std::array<std::array<double, kFuture>, kFusionMethods> step_mean{};
  std::array<double, kFusionMethods> mean{};
};

DriveSummary Summarize(const std::string& drive, bool posed,
                       const std::vector<FusionWindowResult>& windows) {
  DriveSummary s;
  s.drive = drive;
  s.with_poses = posed;
  s.windows = static_cast<int>(windows.size());
  for (int m = 0; m < kFusionMethods; ++m) {
    std::vector<double> all;
    for (int k = 0; k < kFuture; ++k) {
      std::vector<double> v;
      for (const FusionWindowResult& w : windows) v.push_back(w.chamfer[m][k]);
      s.step_mean[m][k] = Mean(v);
      all.insert(all.end(), v.begin(), v.end());
    }
    s.mean[m] = Mean(all);
  }
  return s;
}

std::string Table(const std::vector<DriveSummary>& rows, bool posed,
                  const std::vector<FusionWindowResult>& pooled, nlohmann::json* json) {
  std::string md = absl::StrFormat(
      "\n### %s\n\n| drive | windows | fusion | constant velocity | ray tracing | fusion vs better "
      "|\n|---|---|---|---|---|---|\n",
      posed ? "With the drives' poses" : "Without poses (ICP)");
  std::array<double, kFusionMethods> drive_mean{};
  int drives = 0;
  for (const DriveSummary& r : rows) {
    if (r.with_poses != posed) continue;
    const double better = std::min(r.mean[1], r.mean[2]);
    absl::StrAppendFormat(&md, "| %s | %d | %.3f | %.3f | %.3f | %+.1f%% |\n", r.drive, r.windows,
                          r.mean[0], r.mean[1], r.mean[2], 100.0 * (r.mean[0] / better - 1));
    for (int m = 0; m < kFusionMethods; ++m) drive_mean[m] += r.mean[m];
    ++drives;
  }
  for (double& v : drive_mean) v /= std::max(1, drives);
  const double better_drives = std::min(drive_mean[1], drive_mean[2]);
  absl::StrAppendFormat(
      &md, "| **mean over drives** | %d drives | %.3f | %.3f | %.3f | %+.1f%% |\n", drives,
      drive_mean[0], drive_mean[1], drive_mean[2], 100.0 * (drive_mean[0] / better_drives - 1));
  const DriveSummary all = Summarize("all", posed, pooled);
  const double better_all = std::min(all.mean[1], all.mean[2]);
  absl::StrAppendFormat(&md, "| **all windows** | %d | %.3f | %.3f | %.3f | %+.1f%% |\n",
                        all.windows, all.mean[0], all.mean[1], all.mean[2],
                        100.0 * (all.mean[0] / better_all - 1));
  md +=
      "\nAll windows, per step:\n\n| method | step 1 | step 2 | step 3 | step 4 | step 5 | mean |\n"
      "|---|---|---|---|---|---|---|\n";
  nlohmann::json methods = nlohmann::json::array();
  for (int m = 0; m < kFusionMethods; ++m) {
    absl::StrAppend(&md, "| ", FusionMethodName(m), " |");
    for (int k = 0; k < kFuture; ++k) absl::StrAppendFormat(&md, " %.3f |", all.step_mean[m][k]);
    absl::StrAppendFormat(&md, " %.3f |\n", all.mean[m]);
    methods.push_back({{"method", FusionMethodName(m)},
                       {"steps", all.step_mean[m]},
                       {"mean_over_windows", all.mean[m]},
                       {"mean_over_drives", drive_mean[m]}});
  }
  (*json)[posed ? "with_poses" : "icp"] = {
      {"drives", drives}, {"windows", all.windows}, {"methods", methods}};
  return md;
}

// Per driving regime (driving_regime.h): each label's windows and each method's mean over their
// steps; a window has three labels.
std::string RegimeTable(const std::vector<FusionWindowResult>& pooled, bool posed,
                        nlohmann::json* json) {
  const RegimeThresholds th;
  std::string md = absl::StrFormat(
      "\nPer driving regime (%s; standing < %.1f m/s, slow < %.1f m/s, braking / accelerating "
      "beyond %.1f m/s^2, turning above %.2f rad/s):\n\n| regime | windows | fusion | constant "
      "velocity | ray tracing | fusion vs better |\n|---|---|---|---|---|---|\n",
      posed ? "with poses" : "by ICP", th.standing_mps, th.slow_mps, th.acceleration_mps2,
      th.yaw_rate_rad_s);
  nlohmann::json rows = nlohmann::json::array();
  for (const std::string& label : DrivingRegimeLabels()) {
    std::vector<FusionWindowResult> in;
    for (const FusionWindowResult& w : pooled) {
      const std::vector<std::string> labels = w.regime.Labels();
      if (std::find(labels.begin(), labels.end(), label) != labels.end()) in.push_back(w);
    }
    if (in.empty()) {
      absl::StrAppendFormat(&md, "| %s | 0 | - | - | - | - |\n", label);
      rows.push_back({{"regime", label}, {"windows", 0}});
      continue;
    }
    const DriveSummary s = Summarize(label, posed, in);
    const double better = std::min(s.mean[1], s.mean[2]);
    const double against = 100.0 * (s.mean[0] / better - 1);
    absl::StrAppendFormat(&md, "| %s | %d | %.3f | %.3f | %.3f | %+.1f%% |\n", label, s.windows,
                          s.mean[0], s.mean[1], s.mean[2], against);
    nlohmann::json row = {
        {"regime", label}, {"windows", s.windows}, {"fusion_vs_better_percent", against}};
    for (int m = 0; m < kFusionMethods; ++m) row[FusionMethodName(m)] = s.mean[m];
    rows.push_back(row);
  }
  (*json)[posed ? "regimes_with_poses" : "regimes_icp"] = rows;
  return md;
}

// What the flags ask for (the sensor's: sensor_flags.h).
struct TrainFusionOptions {
  std::string drives;
  std::string out = "fusion.lcm";
  std::string out_dir = "fusion-out";
  bool lodo = true;
  bool fallback = true;
  std::string hidden = "32,32";
  int iterations = 600;
  int batch = 8192;
  double lr = 3e-3;
  double empty_cost = 1.0;
  double empty_cost_relative = 0.0;
  int lodo_windows = 0;
  double max_distance = 4.0;
  int max_windows = 8;
  int pixels_per_step = 8192;
  int constant_velocity_steps = 0;
  double constant_velocity_below = 0;
  int full_choice_weight = 1;
  int seed = 1;
  std::string data_note;
};

TrainFusionOptions TrainFusionOptionsFromFlags() {
  TrainFusionOptions o;
  o.drives = absl::GetFlag(FLAGS_drives);
  o.out = absl::GetFlag(FLAGS_out);
  o.out_dir = absl::GetFlag(FLAGS_out_dir);
  o.lodo = absl::GetFlag(FLAGS_lodo);
  o.fallback = absl::GetFlag(FLAGS_fallback);
  o.hidden = absl::GetFlag(FLAGS_hidden);
  o.iterations = absl::GetFlag(FLAGS_iterations);
  o.batch = absl::GetFlag(FLAGS_batch);
  o.lr = absl::GetFlag(FLAGS_lr);
  o.empty_cost = absl::GetFlag(FLAGS_empty_cost);
  o.empty_cost_relative = absl::GetFlag(FLAGS_empty_cost_relative);
  o.lodo_windows = absl::GetFlag(FLAGS_lodo_windows);
  o.max_distance = absl::GetFlag(FLAGS_max_distance);
  o.max_windows = absl::GetFlag(FLAGS_max_windows);
  o.pixels_per_step = absl::GetFlag(FLAGS_pixels_per_step);
  o.constant_velocity_steps = absl::GetFlag(FLAGS_constant_velocity_steps);
  o.constant_velocity_below = absl::GetFlag(FLAGS_constant_velocity_below);
  o.full_choice_weight = absl::GetFlag(FLAGS_full_choice_weight);
  o.seed = absl::GetFlag(FLAGS_seed);
  o.data_note = absl::GetFlag(FLAGS_data_note);
  return o;
}

// The examples' and the selector's training settings, checked.
struct TrainingSettings {
  FusionExampleOptions examples;
  SelectorTrainingOptions selector;
  int cv_steps = 0;
  float cv_below = 0;
};

absl::StatusOr<TrainingSettings> TrainingSettingsFrom(const TrainFusionOptions& options) {
  TrainingSettings t;
  FusionExampleOptions& eo = t.examples;
  eo.past_frames = kPast;
  eo.future_frames = kFuture;
  eo.max_windows = options.max_windows;
  eo.pixels_per_step = options.pixels_per_step;
  eo.max_distance_m = static_cast<float>(options.max_distance);
  eo.seed = static_cast<uint64_t>(options.seed);
  eo.empty_cost_m2 = static_cast<float>(options.empty_cost);
  eo.empty_cost_relative = static_cast<float>(options.empty_cost_relative);
  if (eo.pixels_per_step < 1 || eo.max_windows < 1 || !(eo.max_distance_m > 0) ||
      eo.empty_cost_relative < 0 || options.lodo_windows < 0) {
    return absl::InvalidArgumentError(
        "--pixels_per_step, --max_windows and --max_distance must be positive, "
        "--empty_cost_relative and --lodo_windows not negative");
  }
  SelectorTrainingOptions& so = t.selector;
  LIDARCAST_ASSIGN_OR_RETURN(so.hidden, ParseHidden(options.hidden));
  so.iterations = options.iterations;
  so.batch = options.batch;
  so.learning_rate = options.lr;
  so.seed = eo.seed;
  t.cv_steps = options.constant_velocity_steps;
  if (t.cv_steps < 0 || t.cv_steps > kMaxConstantVelocitySteps) {
    return absl::InvalidArgumentError(
        absl::StrCat("--constant_velocity_steps must lie in [0, ", kMaxConstantVelocitySteps, "]"));
  }
  t.cv_below = static_cast<float>(options.constant_velocity_below);
  if (!(t.cv_below >= 0.0f && t.cv_below <= kMaxConstantVelocityBelowM)) {
    return absl::InvalidArgumentError(absl::StrCat("--constant_velocity_below must lie in [0, ",
                                                   kMaxConstantVelocityBelowM, "]"));
  }
  eo.constant_velocity_steps = t.cv_steps;
  eo.constant_velocity_below_m = t.cv_below;
  eo.full_choice_weight = options.full_choice_weight;
  if (eo.full_choice_weight < 1 || eo.full_choice_weight > 64) {
    return absl::InvalidArgumentError("--full_choice_weight must lie in [1, 64]");
  }
  if (so.iterations < 1 || so.batch < 1 || !(so.learning_rate > 0) || !(eo.empty_cost_m2 > 0)) {
    return absl::InvalidArgumentError(
        "--iterations, --batch, --lr and --empty_cost must be positive");
  }
  return t;
}

// The drives and each one's training examples.
struct LoadedDrives {
  std::vector<FusionDrive> drives;
  std::vector<FusionExamples> examples;
};

absl::StatusOr<LoadedDrives> LoadDrives(const std::vector<DriveSpec>& specs,
                                        const RangeProjector& projector,
                                        const FusionExampleOptions& eo) {
  LoadedDrives loaded;
  tools::ProgressBar bar("drives", static_cast<int64_t>(specs.size()));
  for (const DriveSpec& s : specs) {
    LIDARCAST_ASSIGN_OR_RETURN(const RecordedDrive recorded,
                               OpenRecordedDrive(s.dir, tools::DriveOptionsFromFlags()));
    LIDARCAST_ASSIGN_OR_RETURN(FusionDrive d, LoadFusionDrive(s.name, recorded, projector));
    if (static_cast<int>(d.ranges.size()) < kPast + kFuture) {
      return absl::InvalidArgumentError(
          absl::StrCat("drive ", s.name, " has fewer than ", kPast + kFuture, " frames"));
    }
    LIDARCAST_ASSIGN_OR_RETURN(FusionExamples e, CollectFusionExamples(d, projector, eo));
    loaded.drives.push_back(std::move(d));
    loaded.examples.push_back(std::move(e));
    bar.Update(static_cast<int64_t>(loaded.drives.size()), s.name);
  }
  bar.Finish();
  return loaded;
}

// Every held-out drive's windows, measured with the selector trained on the other drives.
struct LodoResults {
  std::vector<DriveSummary> rows;
  std::vector<FusionWindowResult> pooled[2];  // [with poses]
  nlohmann::json windows = nlohmann::json::array();
};

absl::StatusOr<LodoResults> MeasureLeaveOneDriveOut(const LoadedDrives& loaded,
                                                    const RangeProjector& projector,
                                                    const TrainingSettings& settings,
                                                    int lodo_windows) {
  const std::vector<FusionDrive>& drives = loaded.drives;
  LodoResults results;
  int total = 0;
  for (const FusionDrive& d : drives) {
    int n = static_cast<int>(d.ranges.size()) - kPast - kFuture + 1;
    if (lodo_windows > 0) n = std::min(n, lodo_windows);
    total += d.poses.empty() ? n : 2 * n;
  }
  tools::ProgressBar bar("leave-one-drive-out", total);
  int done = 0;
  for (size_t held = 0; held < drives.size(); ++held) {
    std::vector<const FusionExamples*> train;
    for (size_t i = 0; i < drives.size(); ++i) {
      if (i != held) train.push_back(&loaded.examples[i]);
    }
    LIDARCAST_ASSIGN_OR_RETURN(FusionSelector selector,
                               TrainFusionSelector(train, settings.selector));
    selector.constant_velocity_steps = settings.cv_steps;
    selector.constant_velocity_below_m = settings.cv_below;
    for (bool posed : {true, false}) {
      if (posed && drives[held].poses.empty()) continue;
      LIDARCAST_ASSIGN_OR_RETURN(
          std::vector<FusionWindowResult> r,
          EvaluateFusion(drives[held], projector, selector, posed, kPast, kFuture, lodo_windows,
                         [&] { bar.Update(++done, drives[held].name); }));
      for (const FusionWindowResult& w : r) {
        nlohmann::json row = {{"drive", drives[held].name},
                              {"first_frame", w.first_frame},
                              {"with_poses", posed},
                              {"regime", w.regime.Labels()},
                              {"speed_mps", w.regime.speed_mps}};
        for (int m = 0; m < kFusionMethods; ++m) row[FusionMethodName(m)] = w.chamfer[m];
        results.windows.push_back(row);
      }
      results.rows.push_back(Summarize(drives[held].name, posed, r));
      std::vector<FusionWindowResult>& pooled = results.pooled[posed ? 1 : 0];
      pooled.insert(pooled.end(), r.begin(), r.end());
    }
  }
  bar.Finish();
  return results;
}

// lodo.md's tables (returned, and printed) and their JSON in `report`.
std::string LodoReport(const LodoResults& results, const SensorConfig& sensor,
                       nlohmann::json* report) {
  std::string md = absl::StrFormat(
      "## Leave-one-drive-out, mean Chamfer distance [m^2] over steps 1-%d at %d x %d\n\nEach "
      "drive measured with the selector trained on all the others.\n",
      kFuture, sensor.height, sensor.width);
  md += Table(results.rows, true, results.pooled[1], report);
  md += RegimeTable(results.pooled[1], true, report);
  md += Table(results.rows, false, results.pooled[0], report);
  md += RegimeTable(results.pooled[0], false, report);
  for (const DriveSummary& r : results.rows) {
    nlohmann::json j = {{"drive", r.drive}, {"with_poses", r.with_poses}, {"windows", r.windows}};
    for (int m = 0; m < kFusionMethods; ++m) {
      j[FusionMethodName(m)] = {{"mean", r.mean[m]}, {"steps", r.step_mean[m]}};
    }
    (*report)["drives"].push_back(j);
  }
  (*report)["windows"] = results.windows;
  std::printf("%s", md.c_str());
  return md;
}

// The model file's metadata: the selector, its sensor and where it came from.
ModelMetadata FusionModelMetadata(const TrainFusionOptions& options,
                                  const std::vector<DriveSpec>& specs, const SensorConfig& sensor,
                                  const TrainingSettings& settings, const FusionSelector& selector,
                                  int64_t rows) {
  const FusionExampleOptions& eo = settings.examples;
  const SelectorTrainingOptions& so = settings.selector;
  ModelMetadata m;
  m.network = RefinerConfig(sensor);
  m.sensor = sensor;
  m.fusion = selector;
  std::string names;
  for (const DriveSpec& s : specs) absl::StrAppend(&names, names.empty() ? "" : ", ", s.name);
  m.provenance.data =
      absl::StrCat(options.data_note.empty() ? std::string("real drives") : options.data_note, ": ",
                   names, " (", rows, " sampled pixels)");
  m.provenance.losses =
      absl::StrFormat("expected squared distance, empty pixel %.2f m^2 + %.2f x the frame's mean",
                      eo.empty_cost_m2, eo.empty_cost_relative);
  m.provenance.code_version = "lidarcast-train-fusion";
  m.provenance.notes = absl::StrFormat(
      "selector %s, %d Adam steps of %d pixels, lr %g, seed %d; constant-velocity points kept "
      "in the first %d frames, and alone where the newest motion is under %.2f m; the TCNet "
      "stage's output layer is zero (the answer is the "
      "selector's choice)",
      options.hidden, so.iterations, so.batch, so.learning_rate, options.seed, settings.cv_steps,
      settings.cv_below);
  return m;
}

// The model file: the metadata and a TCNet stage whose output layer is zero.
absl::Status WriteFusionModel(const ModelMetadata& m, int seed, const std::string& path) {
  try {
    torch::manual_seed(static_cast<uint64_t>(seed));
    TCNet net(m.network);
    torch::NoGradGuard no_grad;
    net->output_layer->conv->weight.zero_();
    if (net->output_layer->conv->bias.defined()) net->output_layer->conv->bias.zero_();
    LIDARCAST_RETURN_IF_ERROR(SaveModel(path, m, net));
  } catch (const c10::Error& e) {
    return absl::InternalError(absl::StrCat("writing the model: ", e.what_without_backtrace()));
  }
  return absl::OkStatus();
}

// A selector that loses to constant velocity leave-one-drive-out is not served: the model answers
// with constant velocity alone (every window slower than kMaxConstantVelocityBelowM a frame).
// Returns what lodo.md says of it.
std::string FallBackWhereConstantVelocityWins(const LodoResults& lodo, TrainingSettings* served,
                                              nlohmann::json* report) {
  std::string worse;
  for (bool posed : {true, false}) {
    if (lodo.pooled[posed ? 1 : 0].empty()) continue;
    const DriveSummary all = Summarize("all", posed, lodo.pooled[posed ? 1 : 0]);
    if (all.mean[0] > all.mean[1]) {
      absl::StrAppendFormat(&worse, "%s%.3f against %.3f %s", worse.empty() ? "" : ", ",
                            all.mean[0], all.mean[1], posed ? "with poses" : "by ICP");
    }
  }
  (*report)["fallback_to_constant_velocity"] = !worse.empty();
  if (worse.empty()) return "";
  served->cv_below = kMaxConstantVelocityBelowM;
  return absl::StrFormat(
      "\n**The model written answers with constant velocity alone** (every window slower than "
      "%.0f m a frame): leave-one-drive-out the selector is behind it over all windows (%s). "
      "`--fallback=false` writes the selector as trained.\n",
      kMaxConstantVelocityBelowM, worse);
}

absl::Status Run() {
  // Debian's LibTorch counts one core on some CPUs: all of them, unless OMP_NUM_THREADS says.
  if (std::getenv("OMP_NUM_THREADS") == nullptr) {
    torch::set_num_threads(internal::ResolveThreads(0));
  }
  const TrainFusionOptions options = TrainFusionOptionsFromFlags();
  LIDARCAST_ASSIGN_OR_RETURN(const std::vector<DriveSpec> specs, ParseDrives(options.drives));
  LIDARCAST_ASSIGN_OR_RETURN(const SensorConfig sensor, tools::SensorFromFlags());
  LIDARCAST_ASSIGN_OR_RETURN(const RangeProjector projector, RangeProjector::Create(sensor));
  LIDARCAST_ASSIGN_OR_RETURN(const TrainingSettings settings, TrainingSettingsFrom(options));
  const auto start = std::chrono::steady_clock::now();
  LIDARCAST_ASSIGN_OR_RETURN(const LoadedDrives loaded,
                             LoadDrives(specs, projector, settings.examples));
  const fs::path out_dir = options.out_dir;
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  nlohmann::json report = {{"drives", nlohmann::json::array()}};
  std::string md;
  TrainingSettings served = settings;
  if (options.lodo) {
    LIDARCAST_ASSIGN_OR_RETURN(
        const LodoResults lodo,
        MeasureLeaveOneDriveOut(loaded, projector, settings, options.lodo_windows));
    md = LodoReport(lodo, sensor, &report);
    if (options.fallback) md += FallBackWhereConstantVelocityWins(lodo, &served, &report);
  }
  std::vector<const FusionExamples*> all;
  int64_t rows = 0;
  for (const FusionExamples& e : loaded.examples) all.push_back(&e), rows += e.rows;
  LIDARCAST_ASSIGN_OR_RETURN(FusionSelector selector, TrainFusionSelector(all, settings.selector));
  selector.empty_cost_m2 = settings.examples.empty_cost_m2;
  selector.constant_velocity_steps = served.cv_steps;
  selector.constant_velocity_below_m = served.cv_below;
  LIDARCAST_RETURN_IF_ERROR(
      WriteFusionModel(FusionModelMetadata(options, specs, sensor, served, selector, rows),
                       options.seed, options.out));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("\nwrote %s (selector: %lld parameters, %lld training pixels), %.0f s\n",
              options.out.c_str(), static_cast<long long>(selector.ParameterCount()),
              static_cast<long long>(rows), seconds);
  report["model"] = options.out;
  report["training_pixels"] = rows;
  report["seconds"] = seconds;
  if (!md.empty()) {
    std::FILE* f = std::fopen((out_dir / "lodo.md").c_str(), "w");
    if (f != nullptr) std::fputs(md.c_str(), f), std::fclose(f);
  }
  return tools::WriteJsonFile(out_dir / "lodo.json", report);
}

}  // namespace
}  // namespace lidarcast

int main(int argc, char** argv) {
  lidarcast::tools::InitTool(
      argc, argv,
      "Trains a fusion model on real drives: per pixel of every predicted frame, a small network\n"
      "chooses the constant-velocity point, the ray-tracing point or the newest scan's point, or\n"
      "leaves the pixel empty. Measures it leave-one-drive-out against both baselines (poses and\n"
      "ICP), then trains on every drive.\n"
      "  lidarcast-train-fusion --drives NAME=DRIVE,NAME=DRIVE,... [--out M] [--out_dir D]\n"
      "Writes the model, D/lodo.md (per-drive tables) and D/lodo.json (per window and step).\n" +
          std::string(lidarcast::tools::DriveInputsHelp()));
  return lidarcast::tools::ExitWith(lidarcast::Run());
}
