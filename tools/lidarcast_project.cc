// lidarcast-project: projects scans into range images and back, writes pictures, arrays and
// the round-trip error, so a person can see what lidarcast makes of a sensor's data.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/json_output.h"
#include "lidarcast/cli/sensor_flags.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/io/kitti_io.h"
#include "lidarcast/io/npy.h"
#include "lidarcast/io/ply.h"
#include "lidarcast/viz/render.h"

ABSL_FLAG(std::string, input, "", "Comma-separated KITTI .bin scans to project (required)");
ABSL_FLAG(std::string, out_dir, "lidarcast-project-out", "Folder for the outputs");
ABSL_FLAG(std::string, anchor, "center", "Re-projection ray per pixel: center or corner");
ABSL_FLAG(bool, npy, true, "Write <scan>_range.npy (H, W) and <scan>_index.npy (H, W)");
ABSL_FLAG(bool, ply, false, "Write the re-projected cloud as <scan>_reprojected.ply");
ABSL_FLAG(bool, png, true, "Write <scan>_range.png and <scan>_bev.png");
ABSL_FLAG(std::string, json_out, "", "Summary JSON (default <out_dir>/project_summary.json)");

namespace lidarcast {
namespace {

namespace fs = std::filesystem;

struct RoundTrip {
  double max_col_error_px = 0.0;  // azimuth distance from source point, in pixels
  double max_row_error_px = 0.0;  // elevation distance, in pixels (points inside the field only)
  double max_range_error_m = 0.0;
  int64_t outside_fov = 0;
};

RoundTrip MeasureRoundTrip(const RangeProjector& projector, const PointCloud& cloud,
                           const RangeImage& image, const PointCloud& back,
                           const std::vector<int32_t>& pixels) {
  const SensorConfig& s = projector.config();
  const double col_rad = 2.0 * M_PI / s.width;
  const double row_rad = s.fov_rad() / s.height;
  RoundTrip rt;
  for (size_t i = 0; i < back.size(); ++i) {
    const Eigen::Vector3d src = cloud.points[image.index[pixels[i]]].cast<double>();
    const Eigen::Vector3d dst = back.points[i].cast<double>();
    double dyaw = std::atan2(dst.y(), dst.x()) - std::atan2(src.y(), src.x());
    dyaw = std::abs(std::remainder(dyaw, 2.0 * M_PI));
    rt.max_col_error_px = std::max(rt.max_col_error_px, dyaw / col_rad);
    rt.max_range_error_m = std::max(rt.max_range_error_m, std::abs(dst.norm() - src.norm()));
    const double pitch = std::asin(src.z() / src.norm());
    if (pitch > s.fov_up_rad() || pitch < s.fov_down_rad()) {
      ++rt.outside_fov;
      continue;
    }
    const double dpitch = std::abs(std::asin(dst.z() / dst.norm()) - pitch);
    rt.max_row_error_px = std::max(rt.max_row_error_px, dpitch / row_rad);
  }
  return rt;
}

absl::StatusOr<nlohmann::json> ProjectOne(const RangeProjector& projector, const fs::path& input,
                                          const fs::path& out_dir, PixelAnchor anchor) {
  LIDARCAST_ASSIGN_OR_RETURN(PointCloud cloud, ReadKittiScan(input));
  projector.Project(cloud);  // once untimed: the first call allocates its buffers
  const auto start = std::chrono::steady_clock::now();
  ProjectionStats stats;
  const RangeImage image = projector.Project(cloud, {}, &stats);
  const double project_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  std::vector<int32_t> pixels;
  ReprojectionOptions ro;
  ro.anchor = anchor;
  const PointCloud back = projector.Reproject(image.range, {}, ro, &pixels);
  const RoundTrip rt = MeasureRoundTrip(projector, cloud, image, back, pixels);

  const std::string stem = input.stem().string();
  const int64_t h = projector.height();
  const int64_t w = projector.width();
  if (absl::GetFlag(FLAGS_npy)) {
    LIDARCAST_RETURN_IF_ERROR(WriteNpy(out_dir / (stem + "_range.npy"), {h, w}, image.range));
    LIDARCAST_RETURN_IF_ERROR(WriteNpy(out_dir / (stem + "_index.npy"), {h, w}, image.index));
  }
  if (absl::GetFlag(FLAGS_ply)) {
    LIDARCAST_RETURN_IF_ERROR(WritePly(out_dir / (stem + "_reprojected.ply"), back));
  }
  if (absl::GetFlag(FLAGS_png)) {
    RangeRenderOptions rr;
    rr.max_range = static_cast<float>(projector.config().max_range_m);
    LIDARCAST_RETURN_IF_ERROR(
        WritePng(out_dir / (stem + "_range.png"), RenderRangeImage(image.range, h, w, rr)));
    BirdsEyeOptions bev;
    bev.title = stem;
    bev.truth_label = "scan";
    bev.prediction_label = "re-projected from the range image";
    LIDARCAST_RETURN_IF_ERROR(
        WritePng(out_dir / (stem + "_bev.png"), RenderBirdsEye(cloud, &back, bev)));
  }
  return nlohmann::json{{"input", input.string()},
                        {"points", stats.input_points},
                        {"dropped_invalid", stats.dropped_invalid},
                        {"occluded", stats.occluded},
                        {"pixels_filled", stats.pixels_filled},
                        {"fill_ratio", double(stats.pixels_filled) / double(h * w)},
                        {"project_ms", project_ms},
                        {"roundtrip_max_col_error_px", rt.max_col_error_px},
                        {"roundtrip_max_row_error_px", rt.max_row_error_px},
                        {"roundtrip_max_range_error_m", rt.max_range_error_m},
                        {"outside_vertical_fov", rt.outside_fov}};
}

void PrintTable(const nlohmann::json& rows) {
  std::printf("%-28s %8s %8s %9s %7s %9s %9s %9s\n", "scan", "points", "occluded", "pixels", "fill",
              "col_err", "row_err", "ms");
  for (const nlohmann::json& r : rows) {
    std::printf("%-28s %8lld %8lld %9lld %6.1f%% %8.3fpx %8.3fpx %9.2f\n",
                fs::path(r["input"].get<std::string>()).filename().c_str(),
                r["points"].get<long long>(), r["occluded"].get<long long>(),
                r["pixels_filled"].get<long long>(), 100.0 * r["fill_ratio"].get<double>(),
                r["roundtrip_max_col_error_px"].get<double>(),
                r["roundtrip_max_row_error_px"].get<double>(), r["project_ms"].get<double>());
  }
}

absl::Status Run() {
  const std::string inputs = absl::GetFlag(FLAGS_input);
  if (inputs.empty()) return absl::InvalidArgumentError("--input is required (see --help)");
  const std::string anchor_name = absl::GetFlag(FLAGS_anchor);
  if (anchor_name != "center" && anchor_name != "corner") {
    return absl::InvalidArgumentError("--anchor must be center or corner");
  }
  const PixelAnchor anchor = anchor_name == "center" ? PixelAnchor::kCenter : PixelAnchor::kCorner;
  LIDARCAST_ASSIGN_OR_RETURN(SensorConfig sensor, tools::SensorFromFlags());
  LIDARCAST_ASSIGN_OR_RETURN(RangeProjector projector, RangeProjector::Create(sensor));
  const fs::path out_dir = absl::GetFlag(FLAGS_out_dir);
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) return absl::PermissionDeniedError(absl::StrCat(out_dir.string(), ": ", ec.message()));

  nlohmann::json rows = nlohmann::json::array();
  for (absl::string_view input : absl::StrSplit(inputs, ',', absl::SkipEmpty())) {
    LIDARCAST_ASSIGN_OR_RETURN(
        nlohmann::json row, ProjectOne(projector, fs::path(std::string(input)), out_dir, anchor));
    rows.push_back(std::move(row));
  }
  PrintTable(rows);
  const nlohmann::json summary = {{"sensor", nlohmann::json::parse(SensorConfigToJson(sensor))},
                                  {"anchor", anchor_name},
                                  {"scans", rows}};
  std::string json_out = absl::GetFlag(FLAGS_json_out);
  if (json_out.empty()) json_out = (out_dir / "project_summary.json").string();
  LIDARCAST_RETURN_IF_ERROR(tools::WriteJsonFile(json_out, summary));
  std::printf("wrote %s and the pictures and arrays beside it\n", json_out.c_str());
  return absl::OkStatus();
}

}  // namespace
}  // namespace lidarcast

int main(int argc, char** argv) {
  lidarcast::tools::InitTool(argc, argv,
                             "Project KITTI .bin scans into range images and back.\n"
                             "  lidarcast-project --input scan.bin[,scan2.bin] [--sensor hdl64e] "
                             "[--out_dir DIR]\nWrites PNGs (range image, bird's-eye view), .npy "
                             "arrays and a JSON summary with the round-trip error.");
  return lidarcast::tools::ExitWith(lidarcast::Run());
}
