// lidarcast-train-fusion: trains a fusion model (PriorKind::kFusion) on real drives: a small
// per-pixel network that chooses, for every pixel of every predicted frame, among the constant-
// velocity point, the ray-tracing point and the newest scan's point, or leaves it empty. It
// measures the choice leave-one-drive-out against both baselines (with the drives' poses and
// with ICP), then trains on every drive and writes the model file.
#include <torch/torch.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <system_error>
#include <vector>

#include "absl/flags/flag.h"
#include "lidarcast/base/parallel_for.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/drive_flags.h"
#include "lidarcast/cli/sensor_flags.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/fusion_fit/constant_velocity_fallback.h"
#include "lidarcast/fusion_fit/drive_specs.h"
#include "lidarcast/fusion_fit/fusion_drives.h"
#include "lidarcast/fusion_fit/fusion_lodo.h"
#include "lidarcast/fusion_fit/fusion_model_writer.h"
#include "lidarcast/fusion_fit/lodo_report.h"
#include "lidarcast/fusion_fit/served_selector.h"
#include "lidarcast/fusion_fit/train_fusion_options.h"
#include "lidarcast/geometry/range_projector.h"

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
ABSL_FLAG(double, newest_within, 0,
          "The newest scan's point is a candidate only where the window's motion moves it by at "
          "most this much (m) by the predicted frame: the unmoved point of a turn or of speed "
          "lies far from the truth (0: everywhere). Applied in the leave-one-drive-out "
          "measurement and stored in the model");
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
  o.newest_within = absl::GetFlag(FLAGS_newest_within);
  o.full_choice_weight = absl::GetFlag(FLAGS_full_choice_weight);
  o.seed = absl::GetFlag(FLAGS_seed);
  o.data_note = absl::GetFlag(FLAGS_data_note);
  o.drive = tools::DriveOptionsFromFlags();
  return o;
}

absl::Status Run(const TrainFusionOptions& options) {
  // Debian's LibTorch counts one core on some CPUs: all of them, unless OMP_NUM_THREADS says.
  if (std::getenv("OMP_NUM_THREADS") == nullptr) {
    torch::set_num_threads(internal::ResolveThreads(0));
  }
  LIDARCAST_ASSIGN_OR_RETURN(const std::vector<DriveSpec> specs, ParseDrives(options.drives));
  LIDARCAST_ASSIGN_OR_RETURN(const SensorConfig sensor, tools::SensorFromFlags());
  LIDARCAST_ASSIGN_OR_RETURN(const RangeProjector projector, RangeProjector::Create(sensor));
  LIDARCAST_ASSIGN_OR_RETURN(const TrainingSettings settings, TrainingSettingsFrom(options));
  const auto start = std::chrono::steady_clock::now();
  LIDARCAST_ASSIGN_OR_RETURN(const LoadedDrives loaded,
                             LoadDrives(specs, options.drive, projector, settings.examples));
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
    std::printf("%s", md.c_str());
    if (options.fallback) md += FallBackWhereConstantVelocityWins(lodo, &served, &report);
  }
  LIDARCAST_ASSIGN_OR_RETURN(const ServedSelector trained, TrainServedSelector(loaded, served));
  LIDARCAST_RETURN_IF_ERROR(
      WriteFusionModel(FusionModelMetadata(options, specs, sensor, served, trained.selector,
                                           trained.training_pixels),
                       options.seed, options.out));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("\nwrote %s (selector: %lld parameters, %lld training pixels), %.0f s\n",
              options.out.c_str(), static_cast<long long>(trained.selector.ParameterCount()),
              static_cast<long long>(trained.training_pixels), seconds);
  report["model"] = options.out;
  report["training_pixels"] = trained.training_pixels;
  report["seconds"] = seconds;
  return WriteLodoFiles(out_dir, md, report);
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
  return lidarcast::tools::ExitWith(lidarcast::Run(lidarcast::TrainFusionOptionsFromFlags()));
}
