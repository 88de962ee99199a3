// lidarcast-fit-sensor: a sensor's geometry (SensorConfig JSON) fitted from its own recordings,
// how well that geometry re-projects the scans, and a range-image picture of one scan.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "absl/flags/flag.h"
#include "absl/strings/str_format.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/dataset_list.h"
#include "lidarcast/cli/drive_flags.h"
#include "lidarcast/cli/json_output.h"
#include "lidarcast/cli/progress_bar.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/geometry/scan_fit.h"
#include "lidarcast/geometry/sensor_fit.h"
#include "lidarcast/viz/render.h"
#include "lidarcast/viz/rgb_image.h"

ABSL_FLAG(std::string, dataset, "",
          "The recordings of one sensor: a drive (KITTI sequence folder, PCD or PLY folder, ROS "
          "bag) or a dataset root with sequences/NN (those of 00-21 it has; ROOT:SEQS picks)");
ABSL_FLAG(int, frames, 20, "Scans used, spread evenly over the drives");
ABSL_FLAG(std::string, name, "fitted", "The fitted sensor's name in SENSOR.json");
ABSL_FLAG(std::string, out, "fitted_sensor.json",
          "The fitted SensorConfig (for --sensor of every tool, and a model's training)");
ABSL_FLAG(std::string, out_dir, "fit-sensor-out",
          "Table (fit.md), JSON (fit.json) and the range image of one scan (range.png)");

namespace lidarcast {
namespace {

namespace fs = std::filesystem;

struct FitSensorOptions {
  std::string dataset, name, out, out_dir;
  int frames = 20;
};

absl::StatusOr<FitSensorOptions> FitSensorOptionsFromFlags() {
  FitSensorOptions o{absl::GetFlag(FLAGS_dataset), absl::GetFlag(FLAGS_name),
                     absl::GetFlag(FLAGS_out), absl::GetFlag(FLAGS_out_dir),
                     absl::GetFlag(FLAGS_frames)};
  if (o.dataset.empty()) return absl::InvalidArgumentError("--dataset is required (see --help)");
  if (o.frames < 1 || o.frames > 1000) return absl::InvalidArgumentError("--frames: 1 to 1000");
  return o;
}

// o.frames scans spread evenly over all frames of the drives.
absl::StatusOr<std::vector<PointCloud>> ReadScans(const FitSensorOptions& o) {
  LIDARCAST_ASSIGN_OR_RETURN(std::vector<ListedDrive> drives,
                             OpenDatasetList(o.dataset, "00-21", tools::DriveOptionsFromFlags()));
  std::vector<std::pair<const RecordedDrive*, int>> frames;
  for (const ListedDrive& d : drives) {
    for (int f = 0; f < d.drive.num_frames(); ++f) frames.push_back({&d.drive, f});
  }
  if (frames.empty()) return absl::InvalidArgumentError("--dataset holds no scans");
  const int n = std::min<int>(o.frames, static_cast<int>(frames.size()));
  std::vector<PointCloud> scans;
  tools::ProgressBar bar("read", n);
  for (int i = 0; i < n; ++i) {
    const auto& [drive, frame] = frames[static_cast<size_t>(i) * frames.size() / n];
    LIDARCAST_ASSIGN_OR_RETURN(PointCloud scan, drive->Scan(frame));
    scans.push_back(std::move(scan));
    bar.Update(i + 1);
  }
  bar.Finish();
  return scans;
}

// How the fitted geometry re-projects the scans: points that keep a pixel of their own, points
// outside its field of view, and how far a pixel's point lands from the point it came from.
struct Reprojection {
  double kept_share = 0, outside_fov_share = 0, mean_error_m = 0, max_error_m = 0;
};

Reprojection MeasureReprojection(const std::vector<PointCloud>& scans,
                                 const RangeProjector& projector) {
  Reprojection r;
  int64_t points = 0, kept = 0, outside = 0, compared = 0;
  double error_sum = 0;
  for (const PointCloud& scan : scans) {
    ProjectionStats stats;
    const RangeImage image = projector.Project(scan, {}, &stats);
    const PointCloud back = projector.Reproject(image.range);
    const ScanFit fit = MeasureScanFit(scan, projector.config());
    points += fit.points;
    outside += fit.outside_fov;
    kept += stats.pixels_filled;
    size_t b = 0;
    for (size_t pixel = 0; pixel < image.range.size(); ++pixel) {
      if (image.range[pixel] <= 0) continue;
      const int32_t source = image.index[pixel];
      if (source >= 0 && b < back.size()) {
        const double e = (back.points[b] - scan.points[source]).norm();
        error_sum += e;
        r.max_error_m = std::max(r.max_error_m, e);
        ++compared;
      }
      ++b;
    }
  }
  if (points > 0) {
    r.kept_share = static_cast<double>(kept) / points;
    r.outside_fov_share = static_cast<double>(outside) / points;
  }
  if (compared > 0) r.mean_error_m = error_sum / compared;
  return r;
}

std::string Table(const FittedSensor& fit, const Reprojection& r, size_t scans) {
  const SensorConfig& c = fit.config;
  return absl::StrFormat(
      "Sensor fitted from %d scans (%d points)\n\n| field | fitted |\n|---|---|\n"
      "| rows (beams found) | %d |\n| vertical field of view | %.2f to %.2f deg |\n"
      "| beams off their rows' centres | mean %.2f, max %.2f rows |\n"
      "| azimuth steps | %d (measured %.4f deg a step) |\n| ranges | %.1f to %.0f m |\n"
      "| mount height | %s |\n\nRe-projected with it: %.1f%% of the points keep a pixel, "
      "%.2f%% lie outside its field of view, round trip %.3f m on average (at most %.3f m).\n",
      scans, fit.points, c.height, c.fov_down_deg, c.fov_up_deg, fit.mean_row_offset,
      fit.max_row_offset, c.width, fit.azimuth_step_deg, c.min_range_m, c.max_range_m,
      fit.mount_height_m > 0 ? absl::StrFormat("%.2f m", fit.mount_height_m) : "not seen",
      100 * r.kept_share, 100 * r.outside_fov_share, r.mean_error_m, r.max_error_m);
}

absl::Status Run() {
  LIDARCAST_ASSIGN_OR_RETURN(const FitSensorOptions o, FitSensorOptionsFromFlags());
  LIDARCAST_ASSIGN_OR_RETURN(const std::vector<PointCloud> scans, ReadScans(o));
  LIDARCAST_ASSIGN_OR_RETURN(const FittedSensor fit, FitSensor(scans, o.name));
  LIDARCAST_ASSIGN_OR_RETURN(const RangeProjector projector, RangeProjector::Create(fit.config));
  const Reprojection r = MeasureReprojection(scans, projector);
  const std::string md = Table(fit, r, scans.size());
  std::printf("%s", md.c_str());
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (std::FILE* f = std::fopen((fs::path(o.out_dir) / "fit.md").c_str(), "w")) {
    std::fputs(md.c_str(), f);
    std::fclose(f);
  }
  if (std::FILE* f = std::fopen(o.out.c_str(), "w")) {
    std::fputs(SensorConfigToJson(fit.config).c_str(), f);
    std::fclose(f);
  } else {
    return absl::InvalidArgumentError(absl::StrCat("cannot write --out ", o.out));
  }
  RangeRenderOptions rr;
  rr.max_range = static_cast<float>(fit.config.max_range_m);
  const RangeImage image = projector.Project(scans[scans.size() / 2], {false});
  LIDARCAST_RETURN_IF_ERROR(
      WritePng(fs::path(o.out_dir) / "range.png",
               RenderRangeImage(image.range, projector.height(), projector.width(), rr)));
  return tools::WriteJsonFile(
      fs::path(o.out_dir) / "fit.json",
      {{"sensor", nlohmann::json::parse(SensorConfigToJson(fit.config))},
       {"scans", scans.size()},
       {"points", fit.points},
       {"beam_elevations_deg", fit.beam_elevations_deg},
       {"mean_row_offset", fit.mean_row_offset},
       {"max_row_offset", fit.max_row_offset},
       {"azimuth_step_deg", fit.azimuth_step_deg},
       {"mount_height_m",
        fit.mount_height_m > 0 ? nlohmann::json(fit.mount_height_m) : nlohmann::json()},
       {"reprojection",
        {{"kept_share", r.kept_share},
         {"outside_fov_share", r.outside_fov_share},
         {"mean_error_m", r.mean_error_m},
         {"max_error_m", r.max_error_m}}}});
}

}  // namespace
}  // namespace lidarcast

int main(int argc, char** argv) {
  lidarcast::tools::InitTool(
      argc, argv,
      "A sensor's geometry fitted from its own recordings: rows and vertical field of view from\n"
      "its beams (the rings of scans stored ring after ring, else the peaks of the points'\n"
      "elevations), azimuth steps, ranges, mount height; how well it re-projects the scans.\n"
      "  lidarcast-fit-sensor --dataset DRIVE [--frames 20] [--out SENSOR.json] [--out_dir DIR]\n"
      "Writes SENSOR.json (for --sensor), DIR/fit.md, DIR/fit.json and DIR/range.png.\n" +
          std::string(lidarcast::tools::DriveInputsHelp()));
  return lidarcast::tools::ExitWith(lidarcast::Run());
}
