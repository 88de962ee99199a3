// lidarcast-eval: the paper's evaluation (Table 1) for a model and the three baselines on a test
// split: Chamfer distance per prediction step, full-scale and sampled, range and mask losses,
// box plots, bird's-eye views and range-image strips.
#include <torch/torch.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "absl/flags/flag.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/drive_flags.h"
#include "lidarcast/cli/json_output.h"
#include "lidarcast/cli/progress_bar.h"
#include "lidarcast/cli/sensor_flags.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/drive/recorded_drive.h"
#include "lidarcast/geometry/chamfer.h"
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
ABSL_FLAG(bool, icp, false, "Baselines estimate the motion by ICP even where poses exist");
ABSL_FLAG(std::string, out_dir, "eval-out", "Table (Markdown), JSON and pictures");

namespace lidarcast {
namespace {

namespace fs = std::filesystem;

struct Frames {
  std::string drive;  // "sequence", or "root/sequence" when several roots are measured
  std::string root;
  std::string id;  // the sequence id, or the drive's file or folder name
  RecordedDrive seq;
  std::vector<std::vector<float>> ranges;        // at the model's size: its input
  std::vector<std::vector<float>> truth_ranges;  // at the evaluation's size: truth, baselines
  std::vector<Pose> poses;                       // LiDAR poses, or empty
};

// The sensor the truth and the baselines are evaluated at.
absl::StatusOr<SensorConfig> TruthSensor(const SensorConfig& model_sensor) {
  const std::string mode = absl::GetFlag(FLAGS_truth_resolution);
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

// The last component of a root ("a/b/" -> "b").
std::string RootName(const fs::path& root) {
  fs::path p = root.lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  return p.filename().string();
}

struct DatasetSpec {
  fs::path root;
  std::vector<std::string> sequences;  // for a root with sequences/
  bool named = false;                  // the sequences were given with the root
};

// "ROOT[:SEQUENCES],ROOT[:SEQUENCES],..." (a colon followed by a sequence list ends a root).
absl::StatusOr<std::vector<DatasetSpec>> ParseDatasets(const std::string& spec,
                                                       const std::string& default_sequences) {
  std::vector<DatasetSpec> out;
  for (absl::string_view item : absl::StrSplit(spec, ',', absl::SkipEmpty())) {
    std::string root(item), sequences = default_sequences;
    const size_t colon = root.rfind(':');
    const bool named = colon != std::string::npos && colon + 1 < root.size();
    if (named) {
      sequences = root.substr(colon + 1);
      root = root.substr(0, colon);
    }
    if (root.empty()) return absl::InvalidArgumentError(absl::StrCat("--dataset: '", item, "'"));
    LIDARCAST_ASSIGN_OR_RETURN(std::vector<std::string> ids, ParseSequenceList(sequences));
    out.push_back({root, std::move(ids), named});
  }
  if (out.empty()) return absl::InvalidArgumentError("--dataset is required (see --help)");
  return out;
}

absl::Status Run() {
  LIDARCAST_ASSIGN_OR_RETURN(
      const std::vector<DatasetSpec> datasets,
      ParseDatasets(absl::GetFlag(FLAGS_dataset), absl::GetFlag(FLAGS_sequences)));
  std::unique_ptr<Engine> engine;
  SensorConfig sensor;
  int past = 5, future = absl::GetFlag(FLAGS_future);
  if (!absl::GetFlag(FLAGS_model).empty()) {
    LIDARCAST_ASSIGN_OR_RETURN(engine, Engine::Load(absl::GetFlag(FLAGS_model)));
    sensor = engine->metadata().sensor;
    past = engine->past_frames();
    future = engine->future_frames();
  } else {
    LIDARCAST_ASSIGN_OR_RETURN(sensor, tools::SensorFromFlags());
  }
  LIDARCAST_ASSIGN_OR_RETURN(const SensorConfig truth_sensor, TruthSensor(sensor));
  const bool same_size = truth_sensor == sensor;
  LIDARCAST_ASSIGN_OR_RETURN(RangeProjector projector, RangeProjector::Create(sensor));
  LIDARCAST_ASSIGN_OR_RETURN(RangeProjector truth_projector, RangeProjector::Create(truth_sensor));
  std::vector<Frames> data;
  std::vector<std::pair<size_t, int>> windows;
  std::string split_name;
  const DriveOptions drive_options = tools::DriveOptionsFromFlags();
  for (const DatasetSpec& ds : datasets) {
    // A root with sequences/ gives its sequences; any other path is one drive.
    const bool has_sequences = fs::is_directory(ds.root / "sequences");
    LIDARCAST_ASSIGN_OR_RETURN(
        std::vector<NamedDrive> drives,
        OpenDrives(ds.root, has_sequences || ds.named ? ds.sequences : std::vector<std::string>{},
                   drive_options));
    for (NamedDrive& named : drives) {
      const std::string& id = named.id;
      const std::string drive =
          datasets.size() == 1 || !has_sequences ? id : absl::StrCat(RootName(ds.root), "/", id);
      Frames fr{drive, ds.root.string(), id, std::move(named.drive), {}, {}, {}};
      fr.truth_ranges.resize(fr.seq.num_frames());
      if (engine) fr.ranges.resize(fr.seq.num_frames());
      std::vector<absl::Status> read(fr.seq.num_frames());
      RunSideBySide(fr.seq.num_frames(), [&](size_t f) {
        absl::StatusOr<PointCloud> c = fr.seq.Scan(static_cast<int>(f));
        if (!c.ok()) {
          read[f] = c.status();
          return;
        }
        if (engine) fr.ranges[f] = projector.Project(*c, {false}).range;
        fr.truth_ranges[f] = truth_projector.Project(*c, {false}).range;
      });
      for (const absl::Status& st : read) LIDARCAST_RETURN_IF_ERROR(st);
      if (fr.seq.has_poses() && !absl::GetFlag(FLAGS_icp)) fr.poses = fr.seq.poses();
      for (int t = 0; t + past + future <= fr.seq.num_frames(); ++t)
        windows.emplace_back(data.size(), t);
      absl::StrAppend(&split_name, split_name.empty() ? "" : ", ", drive);
      data.push_back(std::move(fr));
    }
  }
  if (windows.empty()) return absl::InvalidArgumentError("the split has no complete window");
  const int64_t n = std::min<int64_t>(windows.size(), std::max(1, absl::GetFlag(FLAGS_samples)));

  // The constant-velocity and ray-tracing baselines come from one rendering of the moved past
  // scans (RenderFusionCandidates: the same images as BaselinePredictor's, one ICP for both).
  const std::vector<std::string> baselines = {BaselineName(BaselineKind::kIdentity),
                                              BaselineName(BaselineKind::kConstantVelocity),
                                              BaselineName(BaselineKind::kRayTracing)};
  // A model with a prior refines it at its own size: the ray-tracing baseline, or a fusion
  // model's choice among the baselines' points.
  std::unique_ptr<Predictor> model_prior;
  if (engine) {
    LIDARCAST_ASSIGN_OR_RETURN(model_prior, MakePriorPredictor(engine->metadata()));
  }
  const bool reuse_ray_tracing =
      same_size && engine && engine->metadata().network.prior == PriorKind::kRayTracing;
  // A fusion model at the evaluation's size chooses among the very candidates rendered here.
  const auto* reuse_fusion =
      same_size ? dynamic_cast<const FusedPredictor*>(model_prior.get()) : nullptr;
  std::vector<std::string> methods;
  if (engine) methods.push_back("tcnet");
  for (const auto& b : baselines) methods.push_back(b);
  std::map<std::string, Stats> stats;
  for (const auto& m : methods) stats[m].full.assign(future, {});
  const fs::path out = absl::GetFlag(FLAGS_out_dir);
  std::error_code ec;
  fs::create_directories(out, ec);
  const int64_t pixels = static_cast<int64_t>(sensor.height) * sensor.width;
  struct WindowRecord {
    size_t drive = 0;
    int first_frame = 0;
    std::map<std::string, std::vector<double>> chamfer;  // [method][step], NaN where none
  };
  std::vector<WindowRecord> records;
  // Consecutive windows share their future frames: each true frame's KD-tree is built once.
  std::map<std::pair<size_t, int>, std::shared_ptr<const ChamferTarget>> truth_trees;
  tools::ProgressBar bar("eval", n);
  const auto start = std::chrono::steady_clock::now();
  for (int64_t k = 0; k < n; ++k) {
    const auto [q, t] = windows[k * windows.size() / n];
    const Frames& fr = data[q];
    WindowRecord& record = records.emplace_back();
    record.drive = q;
    record.first_frame = t;
    for (const auto& m : methods) record.chamfer[m].assign(future, std::nan(""));
    PredictorInput in;
    in.past_ranges.assign(fr.truth_ranges.begin() + t, fr.truth_ranges.begin() + t + past);
    if (!fr.poses.empty()) in.past_poses.assign(fr.poses.begin() + t, fr.poses.begin() + t + past);
    std::map<std::string, PredictorOutput> outputs;
    LIDARCAST_ASSIGN_OR_RETURN(const WindowCandidates candidates,
                               RenderFusionCandidates(in, truth_projector, future));
    {
      auto with_mask = [](std::vector<std::vector<float>> ranges) {
        PredictorOutput o;
        for (const auto& r : ranges) {
          std::vector<float> m(r.size());
          for (size_t i = 0; i < r.size(); ++i) m[i] = r[i] > 0 ? 1.0f : 0.0f;
          o.mask_prob.push_back(std::move(m));
        }
        o.ranges = std::move(ranges);
        return o;
      };
      std::vector<std::vector<float>> cv, rt;
      for (const StepCandidates& s : candidates.steps) {
        cv.push_back(s.constant_velocity);
        rt.push_back(s.ray_tracing);
      }
      outputs[baselines[0]] =
          with_mask(std::vector<std::vector<float>>(future, in.past_ranges.back()));
      outputs[baselines[1]] = with_mask(std::move(cv));
      outputs[baselines[2]] = with_mask(std::move(rt));
    }
    if (engine) {
      PredictorInput model_in = in;
      model_in.past_ranges.assign(fr.ranges.begin() + t, fr.ranges.begin() + t + past);
      const torch::Tensor x =
          StackRangeImages({&model_in.past_ranges}, sensor.height, sensor.width);
      torch::Tensor prior;
      if (model_prior) {
        PredictorOutput computed;
        if (reuse_fusion != nullptr) {
          computed = reuse_fusion->Choose(candidates);
        } else if (!reuse_ray_tracing) {
          LIDARCAST_ASSIGN_OR_RETURN(computed, PredictPrior(*model_prior, model_in));
        }
        prior = StackRangeImages(
            {reuse_ray_tracing ? &outputs["ray_tracing"].ranges : &computed.ranges}, sensor.height,
            sensor.width);
      }
      LIDARCAST_ASSIGN_OR_RETURN(EnginePrediction y, engine->Predict(x, {}, prior));
      PredictorOutput o;
      torch::Tensor gt = torch::empty({1, future, sensor.height, sensor.width});
      for (int f = 0; f < future; ++f) {
        const torch::Tensor r = y.range[0][f].cpu().contiguous(),
                            m = y.mask_prob[0][f].cpu().contiguous();
        o.ranges.emplace_back(r.data_ptr<float>(), r.data_ptr<float>() + pixels);
        o.mask_prob.emplace_back(m.data_ptr<float>(), m.data_ptr<float>() + pixels);
        std::memcpy(gt[0][f].data_ptr<float>(), fr.ranges[t + past + f].data(),
                    pixels * sizeof(float));
      }
      stats["tcnet"].range_loss.push_back(RangeLoss(y.range.cpu(), gt).item<double>());
      stats["tcnet"].mask_loss.push_back(MaskLoss(y.mask_logits.cpu(), gt).item<double>());
      outputs["tcnet"] = std::move(o);
    }
    ReprojectionOptions ro;
    ro.mask_threshold = engine ? engine->metadata().network.mask_threshold : 0.5f;
    if (absl::GetFlag(FLAGS_mask_threshold) > 0)
      ro.mask_threshold = static_cast<float>(absl::GetFlag(FLAGS_mask_threshold));
    // The identity's prediction is the newest scan at every step: one cloud and tree a window.
    PointCloud identity_cloud;
    std::vector<int32_t> identity_pixels;
    std::shared_ptr<const ChamferTarget> identity_tree;
    for (int f = 0; f < future; ++f) {
      // One KD-tree of the truth per step, shared by every method; the trees of the truth and of
      // every method's prediction are built side by side (each build is single-threaded).
      const std::vector<float>& truth_range = fr.truth_ranges[t + past + f];
      std::vector<PointCloud> preds(methods.size());
      std::vector<std::vector<int32_t>> pixels(methods.size());
      std::vector<std::shared_ptr<const ChamferTarget>> trees(methods.size() + 1);
      const std::pair<size_t, int> truth_key(q, t + past + f);
      for (auto it = truth_trees.begin(); it != truth_trees.end();) {
        it = it->first.first != q || it->first.second < t + past ? truth_trees.erase(it) : ++it;
      }
      if (auto it = truth_trees.find(truth_key); it != truth_trees.end()) trees.back() = it->second;
      RunSideBySide(methods.size() + 1, [&](size_t i) {
        if (i == methods.size()) {
          if (!trees[i]) {
            trees[i] =
                std::make_shared<ChamferTarget>(truth_projector.Reproject(truth_range).points);
          }
          return;
        }
        const PredictorOutput& o = outputs[methods[i]];
        const RangeProjector& own = methods[i] == "tcnet" ? projector : truth_projector;
        if (methods[i] == baselines[0] && identity_tree) {
          preds[i] = identity_cloud;
          pixels[i] = identity_pixels;
          trees[i] = identity_tree;
          return;
        }
        preds[i] = own.Reproject(o.ranges[f], o.mask_prob[f], ro, &pixels[i]);
        trees[i] = std::make_shared<ChamferTarget>(preds[i].points);
      });
      for (size_t i = 0; i < methods.size(); ++i) {
        if (methods[i] == baselines[0] && !identity_tree) {
          identity_cloud = preds[i];
          identity_pixels = pixels[i];
          identity_tree = trees[i];
        }
      }
      truth_trees[truth_key] = trees.back();
      const ChamferTarget& truth = *trees.back();
      // Every method's Chamfer distance, exact, sharing the distances of points that methods
      // share (the fusion model's points are the baselines'; ray tracing keeps many of constant
      // velocity's): the model last, cells are pixels of the truth's grid (none for a model at
      // another size).
      std::vector<size_t> order;
      for (size_t mi = 0; mi < methods.size(); ++mi) {
        if (methods[mi] != "tcnet") order.push_back(mi);
      }
      for (size_t mi = 0; mi < methods.size(); ++mi) {
        if (methods[mi] == "tcnet") order.push_back(mi);
      }
      std::vector<PredictionWithCells> shared;
      for (size_t mi : order) {
        const bool own_grid = methods[mi] != "tcnet" || same_size;
        shared.push_back({trees[mi].get(), own_grid ? &pixels[mi] : nullptr});
      }
      std::vector<absl::StatusOr<ChamferResult>> chamfer(methods.size(), ChamferResult{});
      {
        std::vector<absl::StatusOr<ChamferResult>> ordered = ChamferDistances(shared, truth);
        for (size_t j = 0; j < order.size(); ++j) chamfer[order[j]] = std::move(ordered[j]);
      }
      for (size_t mi = 0; mi < methods.size(); ++mi) {
        const std::string& m = methods[mi];
        const PredictorOutput& o = outputs[m];
        const bool model_size = m == "tcnet";
        const RangeProjector& own = model_size ? projector : truth_projector;
        const PointCloud& pred = preds[mi];
        if (k == 0 && f == future - 1) {
          BirdsEyeOptions bev;
          bev.title = absl::StrCat(m, ", step ", f + 1, " (window ", t, ")");
          bev.prediction_label = m;
          LIDARCAST_RETURN_IF_ERROR(
              WritePng(out / ("bev_" + m + ".png"),
                       RenderBirdsEye(PointCloud{truth.points(), {}}, &pred, bev)));
          const std::vector<float>& own_truth = model_size ? fr.ranges[t + past + f] : truth_range;
          const int64_t own_pixels = static_cast<int64_t>(own.height()) * own.width();
          RangeRenderOptions rr;
          rr.max_range = static_cast<float>(sensor.max_range_m);
          std::vector<float> masked(own_pixels), gt_mask(own_pixels), pred_mask(own_pixels);
          for (int64_t i = 0; i < own_pixels; ++i) {
            const bool kept = o.mask_prob[f][i] >= ro.mask_threshold;
            masked[i] = kept ? o.ranges[f][i] : -1.0f;
            gt_mask[i] = own_truth[i] > 0 ? rr.max_range : 0.1f;
            pred_mask[i] = kept ? rr.max_range : 0.1f;
          }
          // Strip: true range, masked prediction, predicted range, true mask, predicted mask.
          std::vector<float> strip;
          for (const std::vector<float>* img : std::initializer_list<const std::vector<float>*>{
                   &own_truth, &masked, &o.ranges[f], &gt_mask, &pred_mask})
            strip.insert(strip.end(), img->begin(), img->end());
          LIDARCAST_RETURN_IF_ERROR(
              WritePng(out / ("strip_" + m + ".png"),
                       RenderRangeImage(strip, 5 * own.height(), own.width(), rr)));
        }
        if (pred.points.empty()) continue;
        const absl::StatusOr<ChamferResult>& c = chamfer[mi];
        if (!c.ok()) continue;
        stats[m].full[f].push_back(c->distance);
        record.chamfer[m][f] = c->distance;
        if (absl::GetFlag(FLAGS_sampled)) {
          // Clouds no larger than the sample are taken whole: the full result is the answer.
          auto sampled = [&](int64_t n) {
            const bool whole = static_cast<int64_t>(pred.size()) <= n &&
                               static_cast<int64_t>(truth.points().size()) <= n;
            return whole ? c->distance
                         : SampledChamferDistance(pred.points, truth.points(), n, k)->distance;
          };
          stats[m].sampled32.push_back(sampled(32768));
          stats[m].sampled65.push_back(sampled(65536));
        }
      }
    }
    bar.Update(k + 1);
  }
  bar.Finish();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  LIDARCAST_RETURN_IF_ERROR(WritePng(out / "boxplot_chamfer.png", BoxPlot(methods, stats, future)));

  std::string md = absl::StrFormat(
      "Chamfer distance [m^2], %lld windows of %s, full-scale clouds, truth and "
      "baselines at %d x %d%s\n\n| method |",
      static_cast<long long>(n), split_name, truth_sensor.height, truth_sensor.width,
      engine ? absl::StrFormat(", the model at %d x %d", sensor.height, sensor.width)
             : std::string());
  for (int f = 0; f < future; ++f) absl::StrAppendFormat(&md, " step %d |", f + 1);
  md += " mean (std) | sampled 32,768 | sampled 65,536 |\n|---|";
  for (int f = 0; f < future + 3; ++f) md += "---|";
  md += "\n";
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& m : methods) {
    const Stats& s = stats[m];
    std::vector<double> all;
    nlohmann::json steps = nlohmann::json::array();
    absl::StrAppend(&md, "| ", m, " |");
    for (int f = 0; f < future; ++f) {
      all.insert(all.end(), s.full[f].begin(), s.full[f].end());
      absl::StrAppendFormat(&md, " %.3f |", Mean(s.full[f]));
      steps.push_back({{"step", f + 1},
                       {"mean", Mean(s.full[f])},
                       {"std", StdDev(s.full[f])},
                       {"samples", s.full[f].size()}});
    }
    if (absl::GetFlag(FLAGS_sampled)) {
      absl::StrAppendFormat(&md, " %.3f (%.3f) | %.3f | %.3f |\n", Mean(all), StdDev(all),
                            Mean(s.sampled32), Mean(s.sampled65));
    } else {
      absl::StrAppendFormat(&md, " %.3f (%.3f) | - | - |\n", Mean(all), StdDev(all));
    }
    nlohmann::json row = {{"method", m},
                          {"steps", steps},
                          {"mean", Mean(all)},
                          {"std", StdDev(all)},
                          {"sampled_32768_mean", Mean(s.sampled32)},
                          {"sampled_65536_mean", Mean(s.sampled65)}};
    if (m == "tcnet") row["range_loss"] = Mean(s.range_loss), row["mask_loss"] = Mean(s.mask_loss);
    rows.push_back(row);
  }
  // Per drive: the mean over its windows and steps.
  absl::StrAppend(&md, "\nPer drive, mean over steps 1-", future, ":\n\n| drive | windows |");
  for (const auto& m : methods) absl::StrAppend(&md, " ", m, " |");
  md += "\n|---|---|";
  for (size_t i = 0; i < methods.size(); ++i) md += "---|";
  md += "\n";
  nlohmann::json drives = nlohmann::json::array();
  for (size_t q = 0; q < data.size(); ++q) {
    int count = 0;
    std::map<std::string, std::vector<double>> values;
    for (const WindowRecord& r : records) {
      if (r.drive != q) continue;
      ++count;
      for (const auto& [m, steps] : r.chamfer) {
        for (double v : steps) {
          if (std::isfinite(v)) values[m].push_back(v);
        }
      }
    }
    if (count == 0) continue;
    absl::StrAppendFormat(&md, "| %s | %d |", data[q].drive, count);
    nlohmann::json means = nlohmann::json::object();
    for (const auto& m : methods) {
      absl::StrAppendFormat(&md, " %.3f |", Mean(values[m]));
      means[m] = Mean(values[m]);
    }
    md += "\n";
    drives.push_back({{"drive", data[q].drive},
                      {"dataset", data[q].root},
                      {"sequence", data[q].id},
                      {"windows", count},
                      {"with_poses", !data[q].poses.empty()},
                      {"mean", means}});
  }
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
                          {"chamfer", chamfer}});
  }
  LIDARCAST_RETURN_IF_ERROR(tools::WriteJsonFile(out / "windows.json", per_window));
  if (engine)
    absl::StrAppendFormat(&md, "\nTCNet: L_R %.4f, L_mask %.4f\n", Mean(stats["tcnet"].range_loss),
                          Mean(stats["tcnet"].mask_loss));
  absl::StrAppendFormat(&md, "\n%.3f s per window, all methods and steps\n", seconds / n);
  std::printf("%s", md.c_str());
  std::FILE* f = std::fopen((out / "table.md").c_str(), "w");
  if (f != nullptr) std::fputs(md.c_str(), f), std::fclose(f);
  return tools::WriteJsonFile(out / "eval.json", {{"model", absl::GetFlag(FLAGS_model)},
                                                  {"sequences", split_name},
                                                  {"drives", drives},
                                                  {"windows", n},
                                                  {"truth_height", truth_sensor.height},
                                                  {"truth_width", truth_sensor.width},
                                                  {"seconds_per_window", seconds / n},
                                                  {"methods", rows}});
}

}  // namespace
}  // namespace lidarcast

int main(int argc, char** argv) {
  lidarcast::tools::InitTool(
      argc, argv,
      "The paper's evaluation on a test split: TCNet and the identity, constant-velocity and\n"
      "ray-tracing baselines, Chamfer distance per step (full-scale and sampled), L_R, L_mask.\n"
      "  lidarcast-eval --model M --dataset D[:SEQS][,D2[:SEQS]...] [--sequences 08-10]\n"
      "                 [--samples 200] [--out_dir DIR]\n"
      "Each D is a dataset root with sequences/NN (SEQS or --sequences picks them) or one drive.\n"
      "Writes table.md (Table 1 layout and a per-drive table), eval.json, windows.json (each\n"
      "window's Chamfer distance per method and step), boxplot_chamfer.png, bev_*.png, "
      "strip_*.png.\n" +
          std::string(lidarcast::tools::DriveInputsHelp()));
  return lidarcast::tools::ExitWith(lidarcast::Run());
}
