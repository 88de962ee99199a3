// lidarcast-eval: the paper's evaluation (Table 1) for a model and the three baselines on a test
// split: Chamfer distance per prediction step, full-scale and sampled, range and mask losses,
// box plots, bird's-eye views and range-image strips.
#include <torch/torch.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "absl/flags/flag.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "lidarcast/base/allocator_tuning.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/dataset_list.h"
#include "lidarcast/cli/drive_flags.h"
#include "lidarcast/cli/json_output.h"
#include "lidarcast/cli/progress_bar.h"
#include "lidarcast/cli/sensor_flags.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/drive/recorded_drive.h"
#include "lidarcast/geometry/chamfer.h"
#include "lidarcast/geometry/driving_regime.h"
#include "lidarcast/geometry/ego_motion.h"
#include "lidarcast/geometry/scan_odometry.h"
#include "lidarcast/io/kitti_sequence.h"
#include "lidarcast/predict/baselines.h"
#include "lidarcast/predict/engine.h"
#include "lidarcast/predict/engine_predictor.h"
#include "lidarcast/predict/fused_predictor.h"
#include "lidarcast/predict/fusion_candidates.h"
#include "lidarcast/train/losses.h"
#include "lidarcast/viz/render.h"

ABSL_FLAG(std::string, model, "", "Model file (without one: the baselines only, with --sensor)");
ABSL_FLAG(std::string, dataset, "",
          "Comma-separated: dataset roots holding sequences/, each ROOT or ROOT:SEQUENCES (a root "
          "without its own sequences takes --sequences), or drives (a KITTI sequence folder, a "
          "folder of .pcd or .ply files, a ROS bag); required");
ABSL_FLAG(std::string, sequences, "08-10", "Test sequences of each root without its own");
ABSL_FLAG(int, samples, 200, "Windows at most, spread evenly over the split");
ABSL_FLAG(int, future, 5, "Prediction steps for the baselines when there is no model");
ABSL_FLAG(bool, sampled, false,
          "Also the Chamfer distance on clouds sampled to 32,768 and 65,536 points (slower)");
ABSL_FLAG(double, mask_threshold, -1,
          "Keep the model's pixels whose mask probability reaches this (-1: the model's own)");
ABSL_FLAG(std::string, truth_resolution, "model",
          "model: truth and baselines at the model's range-image size; full: at the sensor "
          "preset's full size (64 x 2048 for hdl64e), the model's answer as it is");
ABSL_FLAG(bool, icp, false,
          "Place every drive's scans by their own registration (--odometry), even where poses "
          "exist (the windows' regimes still come from the poses)");
ABSL_FLAG(std::string, odometry, "session",
          "Where a drive without poses (or any, with --icp) places its scans: session (every scan "
          "registered once, in order, against the map of the ones before, as a server session "
          "does), window (each window's scans registered alone, as a unary Predict does), or "
          "pair (ICP of each window's newest two scans, chained backwards: the older method)");
ABSL_FLAG(std::string, out_dir, "eval-out", "Table (Markdown), JSON and pictures");

namespace lidarcast {
namespace {

// The model's answers in the tables and JSON ("model: NAME" above the tables says which model).
constexpr char kModelMethod[] = "model";

namespace fs = std::filesystem;

struct Frames {
  std::string drive;  // "sequence", or "root/sequence" when several roots are measured
  std::string root;
  std::string id;  // the sequence id, or the drive's file or folder name
  RecordedDrive seq;
  std::vector<std::vector<float>> ranges;        // at the model's size: its input
  std::vector<std::vector<float>> truth_ranges;  // at the evaluation's size: truth, baselines
  std::vector<Pose> poses;                       // LiDAR poses, or empty
  // Frame f + 1 in frame f's coordinates: from the drive's poses where it has them (even with
  // --icp), else from the session odometry of its scans. What the windows' regimes are read from.
  std::vector<Pose> frame_motions;
  double period_s = 0.1;
};

// The drive's scan period: the median gap between its timestamps, else 10 Hz.
double DrivePeriod(const RecordedDrive& drive) {
  const std::vector<int64_t>& t = drive.timestamps_us();
  std::vector<int64_t> gaps;
  for (size_t i = 1; i < t.size(); ++i) {
    if (t[i] > t[i - 1]) gaps.push_back(t[i] - t[i - 1]);
  }
  if (gaps.empty()) return 0.1;
  std::nth_element(gaps.begin(), gaps.begin() + gaps.size() / 2, gaps.end());
  return static_cast<double>(gaps[gaps.size() / 2]) * 1e-6;
}

// The drive's scans registered in order (ScanOdometry), as a server session registers a sensor's.
std::vector<Pose> SessionOdometry(const Frames& fr, const RangeProjector& projector) {
  ScanOdometry odometry;
  std::vector<Pose> poses;
  for (const std::vector<float>& ranges : fr.truth_ranges)
    poses.push_back(odometry.Register(projector.Reproject(ranges)).pose);
  return poses;
}

std::vector<Pose> ConsecutiveMotions(const std::vector<Pose>& poses) {
  std::vector<Pose> motions;
  for (size_t f = 0; f + 1 < poses.size(); ++f)
    motions.push_back(RelativeMotion(poses[f], poses[f + 1]));
  return motions;
}

// The regime of the window of `frames` frames from `first` on.
DrivingRegime WindowRegime(const Frames& fr, int first, int frames) {
  const std::vector<Pose> motions(fr.frame_motions.begin() + first,
                                  fr.frame_motions.begin() + first + frames - 1);
  return ClassifyDrivingRegime(motions, fr.period_s);
}

// The sensor the truth and the baselines are evaluated at.
absl::StatusOr<SensorConfig> TruthSensor(const SensorConfig& model_sensor,
                                         const std::string& mode) {
  if (mode == "model") return model_sensor;
  if (mode != "full") {
    return absl::InvalidArgumentError(
        absl::StrCat("--truth_resolution must be model or full, got '", mode, "'"));
  }
  // A sensor whose size was overridden is named after its preset: "hdl64e-custom",
  // "hdl64e-16x128". The longest preset name it starts with is its preset.
  std::string name;
  for (const std::string& p : SensorPresetNames()) {
    const bool match = model_sensor.name == p || absl::StartsWith(model_sensor.name, p + "-");
    if (match && p.size() > name.size()) name = p;
  }
  absl::StatusOr<SensorConfig> preset = SensorPreset(name);
  if (!preset.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("--truth_resolution full: the sensor '",
                                                   model_sensor.name, "' is not a preset"));
  }
  SensorConfig full = model_sensor;
  full.height = preset->height;
  full.width = preset->width;
  return full;
}

struct Stats {
  std::vector<std::vector<double>> full;  // [step][sample]
  std::vector<double> sampled32, sampled65;
  std::vector<double> range_loss, mask_loss;
};

// job(0), ..., job(n - 1) on all cores.
void RunSideBySide(size_t n, const std::function<void(size_t)>& job) {
  std::atomic<size_t> next{0};
  auto work = [&] {
    for (size_t i = next++; i < n; i = next++) job(i);
  };
  const size_t threads = std::min<size_t>(n, std::max(1u, std::thread::hardware_concurrency()));
  std::vector<std::thread> helpers;
  for (size_t t = 1; t < threads; ++t) helpers.emplace_back(work);
  work();
  for (std::thread& h : helpers) h.join();
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / v.size();
}
double StdDev(const std::vector<double>& v) {
  const double m = Mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return v.size() < 2 ? 0 : std::sqrt(s / (v.size() - 1));
}

RgbImage BoxPlot(const std::vector<std::string>& methods, const std::map<std::string, Stats>& stats,
                 int steps) {
  const Rgb colors[] = {{30, 80, 230}, {220, 30, 30}, {30, 160, 60}, {200, 140, 0}};
  const int w = 160 * steps + 60, h = 420, top = 20, bottom = 380;
  RgbImage img(w, h, Rgb{255, 255, 255});
  double ymax = 1e-9;
  for (const auto& [name, s] : stats)
    for (const auto& v : s.full)
      for (double x : v) ymax = std::max(ymax, x);
  auto y = [&](double v) {
    return static_cast<int>(bottom - (bottom - top) * std::min(1.0, v / ymax));
  };
  auto vline = [&](int x, int y0, int y1, Rgb c) {
    for (int yy = std::min(y0, y1); yy <= std::max(y0, y1); ++yy)
      if (x >= 0 && x < w && yy >= 0 && yy < h) img.at(x, yy) = c;
  };
  auto hline = [&](int x0, int x1, int yy, Rgb c) {
    for (int x = x0; x <= x1; ++x)
      if (x >= 0 && x < w && yy >= 0 && yy < h) img.at(x, yy) = c;
  };
  hline(40, w - 10, bottom, Rgb{0, 0, 0});
  vline(40, top, bottom, Rgb{0, 0, 0});
  for (int f = 0; f < steps; ++f) {
    for (size_t m = 0; m < methods.size(); ++m) {
      std::vector<double> v = stats.at(methods[m]).full[f];
      if (v.empty()) continue;
      std::sort(v.begin(), v.end());
      auto q = [&](double p) { return v[static_cast<size_t>(p * (v.size() - 1))]; };
      const int x0 = 50 + f * 160 + static_cast<int>(m) * 36, x1 = x0 + 26, xc = (x0 + x1) / 2;
      const Rgb c = colors[m % 4];
      vline(xc, y(v.front()), y(q(0.25)), c);
      vline(xc, y(q(0.75)), y(v.back()), c);
      hline(x0 + 8, x1 - 8, y(v.front()), c);
      hline(x0 + 8, x1 - 8, y(v.back()), c);
      for (int yy = y(q(0.75)); yy <= y(q(0.25)); ++yy) {
        vline(x0, yy, yy, c);
        vline(x1, yy, yy, c);
      }
      hline(x0, x1, y(q(0.25)), c);
      hline(x0, x1, y(q(0.75)), c);
      hline(x0, x1, y(q(0.5)), Rgb{255, 140, 0});
    }
  }
  return img;
}

struct WindowRecord {
  size_t drive = 0;
  int first_frame = 0;
  DrivingRegime regime;
  std::map<std::string, std::vector<double>> chamfer;  // [method][step], NaN where none
};

// Each method's mean over the windows' steps (NaN steps left out).
std::map<std::string, double> MeansOver(const std::vector<const WindowRecord*>& windows) {
  std::map<std::string, std::vector<double>> values;
  for (const WindowRecord* r : windows) {
    for (const auto& [m, steps] : r->chamfer) {
      for (double v : steps) {
        if (std::isfinite(v)) values[m].push_back(v);
      }
    }
  }
  std::map<std::string, double> means;
  for (const auto& [m, v] : values) means[m] = Mean(v);
  return means;
}

// The header of a table with a row per group: its name, its windows, each method's mean.
std::string GroupTableHeader(const std::string& group, const std::vector<std::string>& methods,
                             bool against_better) {
  std::string md = absl::StrCat("| ", group, " | windows |");
  for (const auto& m : methods) absl::StrAppend(&md, " ", m, " |");
  if (against_better) md += " model vs the better baseline |";
  md += "\n|---|---|";
  for (size_t i = 0; i < methods.size() + (against_better ? 1 : 0); ++i) md += "---|";
  return md + "\n";
}

// The model against the better of constant velocity and ray tracing, in percent (+: worse).
double AgainstBetterBaseline(const std::map<std::string, double>& means, const std::string& model) {
  const auto cv = means.find(BaselineName(BaselineKind::kConstantVelocity));
  const auto rt = means.find(BaselineName(BaselineKind::kRayTracing));
  const auto mo = means.find(model);
  if (cv == means.end() || rt == means.end() || mo == means.end()) return std::nan("");
  const double better = std::min(cv->second, rt->second);
  return better > 0 ? 100.0 * (mo->second / better - 1.0) : std::nan("");
}

// Per driving regime (driving_regime.h): each label's windows (a window has three labels) and
// each method's mean over their steps; JSON: one object per label with its window count.
nlohmann::json AppendRegimeTable(const std::vector<WindowRecord>& records,
                                 const std::vector<std::string>& methods, const std::string& model,
                                 int future, std::string* md) {
  const RegimeThresholds th;
  absl::StrAppendFormat(md,
                        "\nPer driving regime, mean over steps 1-%d (standing < %.1f m/s, slow "
                        "< %.1f m/s, braking / accelerating beyond %.1f m/s^2, turning above "
                        "%.2f rad/s):\n\n",
                        future, th.standing_mps, th.slow_mps, th.acceleration_mps2,
                        th.yaw_rate_rad_s);
  const bool against = !model.empty();
  *md += GroupTableHeader("regime", methods, against);
  nlohmann::json regimes = nlohmann::json::array();
  for (const std::string& label : DrivingRegimeLabels()) {
    std::vector<const WindowRecord*> in;
    for (const WindowRecord& r : records) {
      const std::vector<std::string> labels = r.regime.Labels();
      if (std::find(labels.begin(), labels.end(), label) != labels.end()) in.push_back(&r);
    }
    const std::map<std::string, double> means = MeansOver(in);
    absl::StrAppendFormat(md, "| %s | %d |", label, in.size());
    nlohmann::json row_means = nlohmann::json::object();
    for (const auto& m : methods) {
      const auto it = means.find(m);
      const double v = it == means.end() ? std::nan("") : it->second;
      absl::StrAppendFormat(md, in.empty() ? " - |" : " %.3f |", v);
      if (!in.empty()) row_means[m] = v;
    }
    nlohmann::json row = {{"regime", label}, {"windows", in.size()}, {"mean", row_means}};
    if (against) {
      const double pct = AgainstBetterBaseline(means, model);
      absl::StrAppendFormat(md, std::isfinite(pct) ? " %+.1f%% |" : " - |", pct);
      if (std::isfinite(pct)) row["model_vs_better_baseline_percent"] = pct;
    }
    *md += "\n";
    regimes.push_back(row);
  }
  return regimes;
}

// What the flags ask for.
struct EvalOptions {
  std::string model;
  std::string dataset;
  std::string sequences;
  int samples = 200;
  int future = 5;
  bool sampled = false;
  double mask_threshold = -1;
  std::string truth_resolution = "model";
  bool icp = false;
  std::string odometry = "session";
  std::string out_dir = "eval-out";
  DriveOptions drive;
  SensorConfig sensor;  // --sensor and its size flags, read only without a model
};

absl::StatusOr<EvalOptions> EvalOptionsFromFlags() {
  EvalOptions o;
  o.model = absl::GetFlag(FLAGS_model);
  o.dataset = absl::GetFlag(FLAGS_dataset);
  o.sequences = absl::GetFlag(FLAGS_sequences);
  o.samples = absl::GetFlag(FLAGS_samples);
  o.future = absl::GetFlag(FLAGS_future);
  o.sampled = absl::GetFlag(FLAGS_sampled);
  o.mask_threshold = absl::GetFlag(FLAGS_mask_threshold);
  o.truth_resolution = absl::GetFlag(FLAGS_truth_resolution);
  o.icp = absl::GetFlag(FLAGS_icp);
  o.odometry = absl::GetFlag(FLAGS_odometry);
  o.out_dir = absl::GetFlag(FLAGS_out_dir);
  o.drive = tools::DriveOptionsFromFlags();
  if (o.model.empty()) {
    LIDARCAST_ASSIGN_OR_RETURN(o.sensor, tools::SensorFromFlags());
  }
  return o;
}

// The model (none: the baselines only) and the sizes the evaluation runs at.
struct EvalSetup {
  std::unique_ptr<Engine> engine;
  SensorConfig sensor;        // the model's input
  SensorConfig truth_sensor;  // the truth's and the baselines'
  bool same_size = true;
  int past = 5;
  int future = 5;
  std::optional<RangeProjector> projector;        // at `sensor`
  std::optional<RangeProjector> truth_projector;  // at `truth_sensor`
};

absl::StatusOr<EvalSetup> LoadModelAndSensors(const EvalOptions& options) {
  EvalSetup s;
  s.future = options.future;
  s.sensor = options.sensor;
  if (!options.model.empty()) {
    LIDARCAST_ASSIGN_OR_RETURN(s.engine, Engine::Load(options.model));
    s.sensor = s.engine->metadata().sensor;
    s.past = s.engine->past_frames();
    s.future = s.engine->future_frames();
  }
  LIDARCAST_ASSIGN_OR_RETURN(s.truth_sensor, TruthSensor(s.sensor, options.truth_resolution));
  s.same_size = s.truth_sensor == s.sensor;
  LIDARCAST_ASSIGN_OR_RETURN(s.projector, RangeProjector::Create(s.sensor));
  LIDARCAST_ASSIGN_OR_RETURN(s.truth_projector, RangeProjector::Create(s.truth_sensor));
  return s;
}

// The drives' scans as range images, where their scans are placed, and the windows over them.
struct EvalDrives {
  std::vector<Frames> data;
  std::vector<std::pair<size_t, int>> windows;  // (drive, first frame)
  std::string split_name;
  double odometry_seconds = 0;
  int64_t odometry_scans = 0;
};

// Every scan of the drive projected at the truth's size (and the model's, with a model).
absl::Status ProjectScans(const EvalSetup& setup, Frames* fr) {
  fr->truth_ranges.resize(fr->seq.num_frames());
  if (setup.engine) fr->ranges.resize(fr->seq.num_frames());
  std::vector<absl::Status> read(fr->seq.num_frames());
  RunSideBySide(fr->seq.num_frames(), [&](size_t f) {
    absl::StatusOr<PointCloud> c = fr->seq.Scan(static_cast<int>(f));
    if (!c.ok()) {
      read[f] = c.status();
      return;
    }
    if (setup.engine) fr->ranges[f] = setup.projector->Project(*c, {false}).range;
    fr->truth_ranges[f] = setup.truth_projector->Project(*c, {false}).range;
  });
  for (const absl::Status& st : read) LIDARCAST_RETURN_IF_ERROR(st);
  return absl::OkStatus();
}

// The drive's poses and frame motions: from its poses, or its scans' session odometry.
void PlaceScans(const EvalOptions& options, const EvalSetup& setup, Frames* fr,
                EvalDrives* drives) {
  fr->period_s = DrivePeriod(fr->seq);
  const bool from_scans = !fr->seq.has_poses() || options.icp;
  std::vector<Pose> odometry;
  if (!fr->seq.has_poses() || (from_scans && options.odometry == "session")) {
    const auto odometry_start = std::chrono::steady_clock::now();
    odometry = SessionOdometry(*fr, *setup.truth_projector);
    drives->odometry_seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - odometry_start).count();
    drives->odometry_scans += fr->seq.num_frames();
  }
  fr->frame_motions = ConsecutiveMotions(fr->seq.has_poses() ? fr->seq.poses() : odometry);
  if (!from_scans) {
    fr->poses = fr->seq.poses();
  } else if (options.odometry == "session") {
    fr->poses = odometry;
  }
}

absl::StatusOr<EvalDrives> LoadDrives(const EvalOptions& options, const EvalSetup& setup) {
  LIDARCAST_ASSIGN_OR_RETURN(std::vector<ListedDrive> drives_listed,
                             OpenDatasetList(options.dataset, options.sequences, options.drive));
  EvalDrives drives;
  for (ListedDrive& listed : drives_listed) {
    Frames fr{listed.name, listed.root, listed.id, std::move(listed.drive), {}, {}, {}, {}};
    LIDARCAST_RETURN_IF_ERROR(ProjectScans(setup, &fr));
    PlaceScans(options, setup, &fr, &drives);
    for (int t = 0; t + setup.past + setup.future <= fr.seq.num_frames(); ++t)
      drives.windows.emplace_back(drives.data.size(), t);
    absl::StrAppend(&drives.split_name, drives.split_name.empty() ? "" : ", ", fr.drive);
    drives.data.push_back(std::move(fr));
  }
  if (drives.windows.empty()) return absl::InvalidArgumentError("the split has no complete window");
  return drives;
}

// Ranges as a prediction that keeps every pixel with a range.
PredictorOutput WithFullMask(std::vector<std::vector<float>> ranges) {
  PredictorOutput o;
  for (const auto& r : ranges) {
    std::vector<float> m(r.size());
    for (size_t i = 0; i < r.size(); ++i) m[i] = r[i] > 0 ? 1.0f : 0.0f;
    o.mask_prob.push_back(std::move(m));
  }
  o.ranges = std::move(ranges);
  return o;
}

struct EvalResults {
  std::map<std::string, Stats> stats;
  std::vector<WindowRecord> records;
  double seconds = 0;
};

// The windows' predictions by every method and their Chamfer distances against the truth, and
// the pictures of the first window.
class WindowEvaluator {
 public:
  WindowEvaluator(const EvalOptions& options, const EvalSetup& setup, const EvalDrives& drives,
                  std::vector<std::string> methods, std::vector<std::string> baselines,
                  const Predictor* model_prior, IcpOptions icp)
      : options_(options),
        setup_(setup),
        drives_(drives),
        methods_(std::move(methods)),
        baselines_(std::move(baselines)),
        model_prior_(model_prior),
        icp_(icp),
        out_(options.out_dir),
        pixels_(static_cast<int64_t>(setup.sensor.height) * setup.sensor.width) {
    reuse_ray_tracing_ = setup.same_size && setup.engine &&
                         setup.engine->metadata().network.prior == PriorKind::kRayTracing;
    // A fusion model at the evaluation's size chooses among the very candidates rendered here.
    reuse_fusion_ = setup.same_size ? dynamic_cast<const FusedPredictor*>(model_prior) : nullptr;
    ro_.mask_threshold = setup.engine ? setup.engine->metadata().network.mask_threshold : 0.5f;
    if (options.mask_threshold > 0) ro_.mask_threshold = static_cast<float>(options.mask_threshold);
    for (const auto& m : methods_) results_.stats[m].full.assign(setup.future, {});
  }

  // Window k of the n spread evenly over the split.
  absl::Status EvaluateWindow(int64_t k, int64_t n);

  EvalResults& results() { return results_; }

 private:
  // The newest scan at every step: one cloud and tree a window.
  struct IdentityCache {
    PointCloud cloud;
    std::vector<int32_t> pixels;
    std::shared_ptr<const ChamferTarget> tree;
  };

  absl::StatusOr<PredictorOutput> PredictWithModel(const Frames& fr, int t,
                                                   const PredictorInput& in,
                                                   const WindowCandidates& candidates,
                                                   const PredictorOutput& ray_tracing);
  absl::Status ScoreStep(int64_t k, size_t q, int t, int f,
                         const std::map<std::string, PredictorOutput>& outputs,
                         IdentityCache* identity, WindowRecord* record);
  absl::Status WritePictures(size_t mi, int t, int f, const PredictorOutput& o,
                             const PointCloud& pred, const ChamferTarget& truth,
                             const std::vector<float>& own_truth);

  const EvalOptions& options_;
  const EvalSetup& setup_;
  const EvalDrives& drives_;
  const std::vector<std::string> methods_;
  const std::vector<std::string> baselines_;
  const Predictor* const model_prior_;
  const IcpOptions icp_;
  const fs::path out_;
  const int64_t pixels_;  // of the model's range image
  bool reuse_ray_tracing_ = false;
  const FusedPredictor* reuse_fusion_ = nullptr;
  ReprojectionOptions ro_;
  // Consecutive windows share their future frames: each true frame's KD-tree is built once.
  std::map<std::pair<size_t, int>, std::shared_ptr<const ChamferTarget>> truth_trees_;
  EvalResults results_;
};

absl::Status WindowEvaluator::EvaluateWindow(int64_t k, int64_t n) {
  const auto [q, t] = drives_.windows[k * drives_.windows.size() / n];
  const Frames& fr = drives_.data[q];
  const int past = setup_.past, future = setup_.future;
  WindowRecord& record = results_.records.emplace_back();
  record.drive = q;
  record.first_frame = t;
  record.regime = WindowRegime(fr, t, past + future);
  for (const auto& m : methods_) record.chamfer[m].assign(future, std::nan(""));
  PredictorInput in;
  in.past_ranges.assign(fr.truth_ranges.begin() + t, fr.truth_ranges.begin() + t + past);
  if (!fr.poses.empty()) in.past_poses.assign(fr.poses.begin() + t, fr.poses.begin() + t + past);
  std::map<std::string, PredictorOutput> outputs;
  LIDARCAST_ASSIGN_OR_RETURN(const WindowCandidates candidates,
                             RenderFusionCandidates(in, *setup_.truth_projector, future, icp_));
  {
    std::vector<std::vector<float>> cv, rt;
    for (const StepCandidates& s : candidates.steps) {
      cv.push_back(s.constant_velocity);
      rt.push_back(s.ray_tracing);
    }
    outputs[baselines_[0]] =
        WithFullMask(std::vector<std::vector<float>>(future, in.past_ranges.back()));
    outputs[baselines_[1]] = WithFullMask(std::move(cv));
    outputs[baselines_[2]] = WithFullMask(std::move(rt));
  }
  if (setup_.engine) {
    LIDARCAST_ASSIGN_OR_RETURN(outputs[kModelMethod],
                               PredictWithModel(fr, t, in, candidates, outputs["ray_tracing"]));
  }
  IdentityCache identity;
  for (int f = 0; f < future; ++f) {
    LIDARCAST_RETURN_IF_ERROR(ScoreStep(k, q, t, f, outputs, &identity, &record));
  }
  return absl::OkStatus();
}

// The model's prediction of the window; its range and mask losses go to the model's stats.
absl::StatusOr<PredictorOutput> WindowEvaluator::PredictWithModel(
    const Frames& fr, int t, const PredictorInput& in, const WindowCandidates& candidates,
    const PredictorOutput& ray_tracing) {
  const SensorConfig& sensor = setup_.sensor;
  const int past = setup_.past, future = setup_.future;
  PredictorInput model_in = in;
  model_in.past_ranges.assign(fr.ranges.begin() + t, fr.ranges.begin() + t + past);
  const torch::Tensor x = StackRangeImages({&model_in.past_ranges}, sensor.height, sensor.width);
  torch::Tensor prior;
  if (model_prior_) {
    PredictorOutput computed;
    if (reuse_fusion_ != nullptr) {
      computed = reuse_fusion_->Choose(candidates);
    } else if (!reuse_ray_tracing_) {
      LIDARCAST_ASSIGN_OR_RETURN(computed, PredictPrior(*model_prior_, model_in));
    }
    prior = StackRangeImages({reuse_ray_tracing_ ? &ray_tracing.ranges : &computed.ranges},
                             sensor.height, sensor.width);
  }
  LIDARCAST_ASSIGN_OR_RETURN(EnginePrediction y, setup_.engine->Predict(x, {}, prior));
  PredictorOutput o;
  torch::Tensor gt = torch::empty({1, future, sensor.height, sensor.width});
  for (int f = 0; f < future; ++f) {
    const torch::Tensor r = y.range[0][f].cpu().contiguous(),
                        m = y.mask_prob[0][f].cpu().contiguous();
    o.ranges.emplace_back(r.data_ptr<float>(), r.data_ptr<float>() + pixels_);
    o.mask_prob.emplace_back(m.data_ptr<float>(), m.data_ptr<float>() + pixels_);
    std::memcpy(gt[0][f].data_ptr<float>(), fr.ranges[t + past + f].data(),
                pixels_ * sizeof(float));
  }
  Stats& model_stats = results_.stats[kModelMethod];
  model_stats.range_loss.push_back(RangeLoss(y.range.cpu(), gt).item<double>());
  model_stats.mask_loss.push_back(MaskLoss(y.mask_logits.cpu(), gt).item<double>());
  return o;
}

// Step f of window k (drive q from frame t): every method's cloud, its Chamfer distance to the
// truth's, and the pictures of the first window's last step.
absl::Status WindowEvaluator::ScoreStep(int64_t k, size_t q, int t, int f,
                                        const std::map<std::string, PredictorOutput>& outputs,
                                        IdentityCache* identity, WindowRecord* record) {
  const Frames& fr = drives_.data[q];
  const int past = setup_.past;
  const RangeProjector& projector = *setup_.projector;
  const RangeProjector& truth_projector = *setup_.truth_projector;
  // One KD-tree of the truth per step, shared by every method; the trees of the truth and of
  // every method's prediction are built side by side (each build is single-threaded).
  const std::vector<float>& truth_range = fr.truth_ranges[t + past + f];
  std::vector<PointCloud> preds(methods_.size());
  std::vector<std::vector<int32_t>> pixels(methods_.size());
  std::vector<std::shared_ptr<const ChamferTarget>> trees(methods_.size() + 1);
  const std::pair<size_t, int> truth_key(q, t + past + f);
  for (auto it = truth_trees_.begin(); it != truth_trees_.end();) {
    it = it->first.first != q || it->first.second < t + past ? truth_trees_.erase(it) : ++it;
  }
  if (auto it = truth_trees_.find(truth_key); it != truth_trees_.end()) trees.back() = it->second;
  RunSideBySide(methods_.size() + 1, [&](size_t i) {
    if (i == methods_.size()) {
      if (!trees[i]) {
        trees[i] = std::make_shared<ChamferTarget>(truth_projector.Reproject(truth_range).points);
      }
      return;
    }
    const PredictorOutput& o = outputs.at(methods_[i]);
    const RangeProjector& own = methods_[i] == kModelMethod ? projector : truth_projector;
    if (methods_[i] == baselines_[0] && identity->tree) {
      preds[i] = identity->cloud;
      pixels[i] = identity->pixels;
      trees[i] = identity->tree;
      return;
    }
    preds[i] = own.Reproject(o.ranges[f], o.mask_prob[f], ro_, &pixels[i]);
    trees[i] = std::make_shared<ChamferTarget>(preds[i].points);
  });
  for (size_t i = 0; i < methods_.size(); ++i) {
    if (methods_[i] == baselines_[0] && !identity->tree) {
      identity->cloud = preds[i];
      identity->pixels = pixels[i];
      identity->tree = trees[i];
    }
  }
  truth_trees_[truth_key] = trees.back();
  const ChamferTarget& truth = *trees.back();
  // Every method's Chamfer distance, exact, sharing the distances of points that methods
  // share (the fusion model's points are the baselines'; ray tracing keeps many of constant
  // velocity's): the model last, cells are pixels of the truth's grid (none for a model at
  // another size).
  std::vector<size_t> order;
  for (size_t mi = 0; mi < methods_.size(); ++mi) {
    if (methods_[mi] != kModelMethod) order.push_back(mi);
  }
  for (size_t mi = 0; mi < methods_.size(); ++mi) {
    if (methods_[mi] == kModelMethod) order.push_back(mi);
  }
  std::vector<PredictionWithCells> shared;
  for (size_t mi : order) {
    const bool own_grid = methods_[mi] != kModelMethod || setup_.same_size;
    shared.push_back({trees[mi].get(), own_grid ? &pixels[mi] : nullptr});
  }
  std::vector<absl::StatusOr<ChamferResult>> chamfer(methods_.size(), ChamferResult{});
  {
    std::vector<absl::StatusOr<ChamferResult>> ordered = ChamferDistances(shared, truth);
    for (size_t j = 0; j < order.size(); ++j) chamfer[order[j]] = std::move(ordered[j]);
  }
  for (size_t mi = 0; mi < methods_.size(); ++mi) {
    const std::string& m = methods_[mi];
    const PointCloud& pred = preds[mi];
    if (k == 0 && f == setup_.future - 1) {
      const std::vector<float>& own_truth =
          m == kModelMethod ? fr.ranges[t + past + f] : truth_range;
      LIDARCAST_RETURN_IF_ERROR(WritePictures(mi, t, f, outputs.at(m), pred, truth, own_truth));
    }
    if (pred.points.empty()) continue;
    const absl::StatusOr<ChamferResult>& c = chamfer[mi];
    if (!c.ok()) continue;
    Stats& s = results_.stats[m];
    s.full[f].push_back(c->distance);
    record->chamfer[m][f] = c->distance;
    if (options_.sampled) {
      // Clouds no larger than the sample are taken whole: the full result is the answer.
      auto sampled = [&](int64_t n) {
        const bool whole = static_cast<int64_t>(pred.size()) <= n &&
                           static_cast<int64_t>(truth.points().size()) <= n;
        return whole ? c->distance
                     : SampledChamferDistance(pred.points, truth.points(), n, k)->distance;
      };
      s.sampled32.push_back(sampled(32768));
      s.sampled65.push_back(sampled(65536));
    }
  }
  return absl::OkStatus();
}

// bev_METHOD.png and strip_METHOD.png of method mi's prediction at step f of window t.
absl::Status WindowEvaluator::WritePictures(size_t mi, int t, int f, const PredictorOutput& o,
                                            const PointCloud& pred, const ChamferTarget& truth,
                                            const std::vector<float>& own_truth) {
  const std::string& m = methods_[mi];
  const RangeProjector& own = m == kModelMethod ? *setup_.projector : *setup_.truth_projector;
  BirdsEyeOptions bev;
  bev.title = absl::StrCat(m, ", step ", f + 1, " (window ", t, ")");
  bev.prediction_label = m;
  LIDARCAST_RETURN_IF_ERROR(WritePng(out_ / ("bev_" + m + ".png"),
                                     RenderBirdsEye(PointCloud{truth.points(), {}}, &pred, bev)));
  const int64_t own_pixels = static_cast<int64_t>(own.height()) * own.width();
  RangeRenderOptions rr;
  rr.max_range = static_cast<float>(setup_.sensor.max_range_m);
  std::vector<float> masked(own_pixels), gt_mask(own_pixels), pred_mask(own_pixels);
  for (int64_t i = 0; i < own_pixels; ++i) {
    const bool kept = o.mask_prob[f][i] >= ro_.mask_threshold;
    masked[i] = kept ? o.ranges[f][i] : -1.0f;
    gt_mask[i] = own_truth[i] > 0 ? rr.max_range : 0.1f;
    pred_mask[i] = kept ? rr.max_range : 0.1f;
  }
  // Strip: true range, masked prediction, predicted range, true mask, predicted mask.
  std::vector<float> strip;
  for (const std::vector<float>* img : std::initializer_list<const std::vector<float>*>{
           &own_truth, &masked, &o.ranges[f], &gt_mask, &pred_mask})
    strip.insert(strip.end(), img->begin(), img->end());
  return WritePng(out_ / ("strip_" + m + ".png"),
                  RenderRangeImage(strip, 5 * own.height(), own.width(), rr));
}

// The table of the methods' Chamfer distance per step (Table 1's layout); JSON: a row per method.
nlohmann::json AppendMethodTable(const EvalOptions& options, const EvalSetup& setup,
                                 const std::string& split_name, int64_t n,
                                 const std::vector<std::string>& methods,
                                 const std::map<std::string, Stats>& stats, std::string* md) {
  const int future = setup.future;
  *md = absl::StrFormat(
      "Chamfer distance [m^2], %lld windows of %s, full-scale clouds, truth and "
      "baselines at %d x %d%s\n\n| method |",
      static_cast<long long>(n), split_name, setup.truth_sensor.height, setup.truth_sensor.width,
      setup.engine ? absl::StrFormat(", the model (%s) at %d x %d",
                                     std::filesystem::path(options.model).stem().string(),
                                     setup.sensor.height, setup.sensor.width)
                   : std::string());
  for (int f = 0; f < future; ++f) absl::StrAppendFormat(md, " step %d |", f + 1);
  *md += " mean (std) | sampled 32,768 | sampled 65,536 |\n|---|";
  for (int f = 0; f < future + 3; ++f) *md += "---|";
  *md += "\n";
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& m : methods) {
    const Stats& s = stats.at(m);
    std::vector<double> all;
    nlohmann::json steps = nlohmann::json::array();
    absl::StrAppend(md, "| ", m, " |");
    for (int f = 0; f < future; ++f) {
      all.insert(all.end(), s.full[f].begin(), s.full[f].end());
      absl::StrAppendFormat(md, " %.3f |", Mean(s.full[f]));
      steps.push_back({{"step", f + 1},
                       {"mean", Mean(s.full[f])},
                       {"std", StdDev(s.full[f])},
                       {"samples", s.full[f].size()}});
    }
    if (options.sampled) {
      absl::StrAppendFormat(md, " %.3f (%.3f) | %.3f | %.3f |\n", Mean(all), StdDev(all),
                            Mean(s.sampled32), Mean(s.sampled65));
    } else {
      absl::StrAppendFormat(md, " %.3f (%.3f) | - | - |\n", Mean(all), StdDev(all));
    }
    nlohmann::json row = {{"method", m},
                          {"steps", steps},
                          {"mean", Mean(all)},
                          {"std", StdDev(all)},
                          {"sampled_32768_mean", Mean(s.sampled32)},
                          {"sampled_65536_mean", Mean(s.sampled65)}};
    if (m == kModelMethod)
      row["range_loss"] = Mean(s.range_loss), row["mask_loss"] = Mean(s.mask_loss);
    rows.push_back(row);
  }
  return rows;
}

// Per drive: the mean over its windows and steps; JSON: one object per drive.
nlohmann::json AppendDriveTable(const std::vector<Frames>& data,
                                const std::vector<WindowRecord>& records,
                                const std::vector<std::string>& methods, int future,
                                std::string* md) {
  absl::StrAppend(md, "\nPer drive, mean over steps 1-", future, ":\n\n",
                  GroupTableHeader("drive", methods, false));
  nlohmann::json drives = nlohmann::json::array();
  for (size_t q = 0; q < data.size(); ++q) {
    std::vector<const WindowRecord*> in;
    for (const WindowRecord& r : records) {
      if (r.drive == q) in.push_back(&r);
    }
    if (in.empty()) continue;
    const std::map<std::string, double> values = MeansOver(in);
    absl::StrAppendFormat(md, "| %s | %d |", data[q].drive, in.size());
    nlohmann::json means = nlohmann::json::object();
    for (const auto& m : methods) {
      const auto it = values.find(m);
      const double v = it == values.end() ? 0.0 : it->second;
      absl::StrAppendFormat(md, " %.3f |", v);
      means[m] = v;
    }
    *md += "\n";
    drives.push_back({{"drive", data[q].drive},
                      {"dataset", data[q].root},
                      {"sequence", data[q].id},
                      {"windows", in.size()},
                      {"with_poses", !data[q].poses.empty()},
                      {"mean", means}});
  }
  return drives;
}

// windows.json: each window's drive, regime and Chamfer distance per method and step.
nlohmann::json WindowsJson(const std::vector<Frames>& data,
                           const std::vector<WindowRecord>& records) {
  nlohmann::json per_window = nlohmann::json::array();
  for (const WindowRecord& r : records) {
    nlohmann::json chamfer = nlohmann::json::object();
    for (const auto& [m, steps] : r.chamfer) {
      nlohmann::json v = nlohmann::json::array();
      for (double x : steps) v.push_back(std::isfinite(x) ? nlohmann::json(x) : nlohmann::json());
      chamfer[m] = v;
    }
    per_window.push_back({{"drive", data[r.drive].drive},
                          {"dataset", data[r.drive].root},
                          {"sequence", data[r.drive].id},
                          {"first_frame", r.first_frame},
                          {"with_poses", !data[r.drive].poses.empty()},
                          {"regime",
                           {{"labels", r.regime.Labels()},
                            {"speed_mps", r.regime.speed_mps},
                            {"acceleration_mps2", r.regime.acceleration_mps2},
                            {"yaw_rate_rad_s", r.regime.yaw_rate_rad_s}}},
                          {"chamfer", chamfer}});
  }
  return per_window;
}

// table.md (printed too), windows.json and eval.json.
absl::Status WriteReport(const EvalOptions& options, const EvalSetup& setup,
                         const EvalDrives& drives, const std::vector<std::string>& methods,
                         const Predictor* model_prior, int64_t n, const EvalResults& results) {
  const fs::path out = options.out_dir;
  std::string md;
  const nlohmann::json rows =
      AppendMethodTable(options, setup, drives.split_name, n, methods, results.stats, &md);
  const std::string model_name = setup.engine ? kModelMethod : "";
  const nlohmann::json drive_rows =
      AppendDriveTable(drives.data, results.records, methods, setup.future, &md);
  const nlohmann::json regimes =
      AppendRegimeTable(results.records, methods, model_name, setup.future, &md);
  LIDARCAST_RETURN_IF_ERROR(
      tools::WriteJsonFile(out / "windows.json", WindowsJson(drives.data, results.records)));
  if (setup.engine && dynamic_cast<const FusedPredictor*>(model_prior) == nullptr) {
    absl::StrAppendFormat(&md, "\nTCNet: L_R %.4f, L_mask %.4f\n",
                          Mean(results.stats.at(kModelMethod).range_loss),
                          Mean(results.stats.at(kModelMethod).mask_loss));
  }
  absl::StrAppendFormat(&md, "\n%.3f s per window, all methods and steps\n", results.seconds / n);
  std::printf("%s", md.c_str());
  std::FILE* f = std::fopen((out / "table.md").c_str(), "w");
  if (f != nullptr) std::fputs(md.c_str(), f), std::fclose(f);
  return tools::WriteJsonFile(
      out / "eval.json",
      {{"model", options.model},
       {"sequences", drives.split_name},
       {"drives", drive_rows},
       {"regimes", regimes},
       {"windows", n},
       {"truth_height", setup.truth_sensor.height},
       {"truth_width", setup.truth_sensor.width},
       {"seconds_per_window", results.seconds / n},
       {"odometry", options.odometry},
       {"odometry_seconds_per_scan",
        drives.odometry_scans > 0 ? drives.odometry_seconds / drives.odometry_scans : 0.0},
       {"methods", rows}});
}

absl::Status Run() {
  LIDARCAST_ASSIGN_OR_RETURN(const EvalOptions options, EvalOptionsFromFlags());
  LIDARCAST_ASSIGN_OR_RETURN(const EvalSetup setup, LoadModelAndSensors(options));
  if (options.odometry != "session" && options.odometry != "window" && options.odometry != "pair") {
    return absl::InvalidArgumentError(
        absl::StrCat("--odometry must be session, window or pair, got '", options.odometry, "'"));
  }
  IcpOptions icp;
  icp.newest_pair_only = options.odometry == "pair";
  LIDARCAST_ASSIGN_OR_RETURN(const EvalDrives drives, LoadDrives(options, setup));
  const int64_t n = std::min<int64_t>(drives.windows.size(), std::max(1, options.samples));

  // The constant-velocity and ray-tracing baselines come from one rendering of the moved past
  // scans (RenderFusionCandidates: the same images as BaselinePredictor's, one ICP for both).
  std::vector<std::string> baselines = {BaselineName(BaselineKind::kIdentity),
                                        BaselineName(BaselineKind::kConstantVelocity),
                                        BaselineName(BaselineKind::kRayTracing)};
  // A model with a prior refines it at its own size: the ray-tracing baseline, or a fusion
  // model's choice among the baselines' points.
  std::unique_ptr<Predictor> model_prior;
  if (setup.engine) {
    LIDARCAST_ASSIGN_OR_RETURN(model_prior, MakePriorPredictor(setup.engine->metadata()));
  }
  std::vector<std::string> methods;
  if (setup.engine) methods.push_back(kModelMethod);
  for (const auto& b : baselines) methods.push_back(b);
  std::error_code ec;
  fs::create_directories(options.out_dir, ec);
  WindowEvaluator evaluator(options, setup, drives, methods, std::move(baselines),
                            model_prior.get(), icp);
  tools::ProgressBar bar("eval", n);
  const auto start = std::chrono::steady_clock::now();
  for (int64_t k = 0; k < n; ++k) {
    LIDARCAST_RETURN_IF_ERROR(evaluator.EvaluateWindow(k, n));
    bar.Update(k + 1);
  }
  bar.Finish();
  EvalResults& results = evaluator.results();
  results.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  LIDARCAST_RETURN_IF_ERROR(WritePng(fs::path(options.out_dir) / "boxplot_chamfer.png",
                                     BoxPlot(methods, results.stats, setup.future)));
  return WriteReport(options, setup, drives, methods, model_prior.get(), n, results);
}

}  // namespace
}  // namespace lidarcast

int main(int argc, char** argv) {
  lidarcast::TuneAllocatorForWindows();
  lidarcast::tools::InitTool(
      argc, argv,
      "The paper's evaluation on a test split: TCNet and the identity, constant-velocity and\n"
      "ray-tracing baselines, Chamfer distance per step (full-scale and sampled), L_R, L_mask.\n"
      "  lidarcast-eval --model M --dataset D[:SEQS][,D2[:SEQS]...] [--sequences 08-10]\n"
      "                 [--samples 200] [--out_dir DIR]\n"
      "Each D is a dataset root with sequences/NN (SEQS or --sequences picks them) or one drive.\n"
      "Writes table.md (Table 1 layout, a per-drive and a per-regime table), eval.json, "
      "windows.json (each\n"
      "window's Chamfer distance per method and step), boxplot_chamfer.png, bev_*.png, "
      "strip_*.png.\n" +
          std::string(lidarcast::tools::DriveInputsHelp()));
  return lidarcast::tools::ExitWith(lidarcast::Run());
}
