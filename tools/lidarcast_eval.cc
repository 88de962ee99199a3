// lidarcast-eval: the paper's evaluation (Table 1) for a model and the three baselines on a test
// split: Chamfer distance per prediction step, full-scale and sampled, range and mask losses,
// box plots, bird's-eye views and range-image strips.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "lidarcast/base/allocator_tuning.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/drive_flags.h"
#include "lidarcast/cli/progress_bar.h"
#include "lidarcast/cli/sensor_flags.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/evaluation/eval_drives.h"
#include "lidarcast/evaluation/eval_options.h"
#include "lidarcast/evaluation/eval_report.h"
#include "lidarcast/evaluation/eval_setup.h"
#include "lidarcast/evaluation/window_evaluator.h"
#include "lidarcast/predict/engine_predictor.h"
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

namespace fs = std::filesystem;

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

absl::Status Run() {
  LIDARCAST_ASSIGN_OR_RETURN(const EvalOptions options, EvalOptionsFromFlags());
  LIDARCAST_ASSIGN_OR_RETURN(const EvalSetup setup, LoadModelAndSensors(options));
  LIDARCAST_RETURN_IF_ERROR(ValidateEvalOptions(options));
  IcpOptions icp;
  icp.newest_pair_only = options.odometry == "pair";
  LIDARCAST_ASSIGN_OR_RETURN(const EvalDrives drives, LoadEvalDrives(options, setup));
  const int64_t n = std::min<int64_t>(drives.windows.size(), std::max(1, options.samples));

  // A model with a prior refines it at its own size: the ray-tracing baseline, or a fusion
  // model's choice among the baselines' points. The constant-velocity and ray-tracing baselines
  // come from one rendering of the moved past scans (RenderFusionCandidates: the same images as
  // BaselinePredictor's, one ICP for both).
  std::unique_ptr<Predictor> model_prior;
  std::vector<std::string> methods;
  if (setup.engine) {
    LIDARCAST_ASSIGN_OR_RETURN(model_prior, MakePriorPredictor(setup.engine->metadata()));
    methods.push_back(kModelMethod);
  }
  for (const std::string& b : EvaluatedBaselines()) methods.push_back(b);
  std::error_code ec;
  fs::create_directories(options.out_dir, ec);
  WindowEvaluator evaluator(options, setup, drives, methods, model_prior.get(), icp);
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
                                     ChamferBoxPlot(methods, results.stats, setup.future)));
  return WriteEvalReport(options, setup, drives, methods, model_prior.get(), n, results);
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
