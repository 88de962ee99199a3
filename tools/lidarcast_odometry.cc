// lidarcast-odometry: how well the scans alone place a sensor, against a drive's true poses:
// the session odometry (every scan registered once against a local map of the ones before) and
// the older newest-pair ICP, chained; KITTI's relative errors, per-frame errors, time per scan.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>

#include "absl/flags/flag.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/dataset_list.h"
#include "lidarcast/cli/drive_flags.h"
#include "lidarcast/cli/json_output.h"
#include "lidarcast/cli/progress_bar.h"
#include "lidarcast/cli/sensor_flags.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/geometry/ego_motion.h"
#include "lidarcast/geometry/odometry_error.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/geometry/scan_odometry.h"

ABSL_FLAG(std::string, dataset, "",
          "Comma-separated dataset roots (ROOT or ROOT:SEQUENCES) and drives, as lidarcast-eval "
          "takes them; drives without poses are left out; required");
ABSL_FLAG(std::string, sequences, "00-10", "Sequences of each root without its own");
ABSL_FLAG(std::string, lengths, "5,10,20,40",
          "Path lengths of KITTI's relative-error segments, metres (KITTI's own: 100-800 m, "
          "longer than short drives)");
ABSL_FLAG(int, threads, 1,
          "Threads of each registration (0: all cores); 1 compares the methods' cost per core, "
          "which is what a server serving many sensors pays");
ABSL_FLAG(std::string, out_dir, "odometry-out", "Table (Markdown) and JSON");

namespace lidarcast {
namespace {

namespace fs = std::filesystem;

struct MethodResult {
  std::string method;
  std::vector<Pose> poses;
  double seconds = 0;
};

MethodResult SessionOdometry(const std::vector<PointCloud>& clouds, int threads) {
  MethodResult r{"session odometry", {}, 0};
  const auto start = std::chrono::steady_clock::now();
  OdometryOptions options;
  options.threads = threads;
  ScanOdometry odometry(options);
  for (const PointCloud& c : clouds) r.poses.push_back(odometry.Register(c).pose);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

// Each newest pair by point-to-plane ICP from the identity, as windows were placed before the
// session odometry; a failed pair stands still.
MethodResult NewestPairIcp(const std::vector<PointCloud>& clouds, int threads) {
  MethodResult r{"newest-pair ICP", {Pose::Identity()}, 0};
  const auto start = std::chrono::steady_clock::now();
  IcpOptions options;
  options.threads = threads;
  for (size_t f = 1; f < clouds.size(); ++f) {
    absl::StatusOr<IcpResult> m =
        EstimateMotionIcp(clouds[f], clouds[f - 1], Pose::Identity(), options);
    r.poses.push_back(r.poses.back() * (m.ok() ? m->motion : Pose::Identity()));
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

absl::StatusOr<std::vector<double>> ParseLengths(const std::string& spec) {
  std::vector<double> lengths;
  for (absl::string_view item : absl::StrSplit(spec, ',', absl::SkipEmpty())) {
    double v = 0;
    if (!absl::SimpleAtod(item, &v) || !(v > 0) || v > 1e5)
      return absl::InvalidArgumentError(absl::StrCat("--lengths: '", item, "' is not a length"));
    lengths.push_back(v);
  }
  if (lengths.empty()) return absl::InvalidArgumentError("--lengths is empty");
  return lengths;
}

std::string Row(const std::string& drive, const std::string& method, const OdometryError& e,
                double ms_per_scan) {
  return absl::StrFormat("| %s | %s | %d | %d | %.2f | %.2f | %.3f | %.3f | %.1f |\n", drive,
                         method, e.frames + 1, e.segments, e.translation_percent,
                         e.rotation_deg_per_100m, e.frame_translation_m, e.frame_rotation_deg,
                         ms_per_scan);
}

nlohmann::json Json(const std::string& drive, const std::string& method, const OdometryError& e,
                    double ms_per_scan) {
  return {{"drive", drive},
          {"method", method},
          {"frames", e.frames + 1},
          {"segments", e.segments},
          {"translation_percent", e.translation_percent},
          {"rotation_deg_per_100m", e.rotation_deg_per_100m},
          {"frame_translation_m", e.frame_translation_m},
          {"frame_rotation_deg", e.frame_rotation_deg},
          {"ms_per_scan", ms_per_scan}};
}

absl::Status Run() {
  LIDARCAST_ASSIGN_OR_RETURN(const std::vector<double> lengths,
                             ParseLengths(absl::GetFlag(FLAGS_lengths)));
  LIDARCAST_ASSIGN_OR_RETURN(const SensorConfig sensor, tools::SensorFromFlags());
  LIDARCAST_ASSIGN_OR_RETURN(const RangeProjector projector, RangeProjector::Create(sensor));
  LIDARCAST_ASSIGN_OR_RETURN(
      std::vector<ListedDrive> drives,
      OpenDatasetList(absl::GetFlag(FLAGS_dataset), absl::GetFlag(FLAGS_sequences),
                      tools::DriveOptionsFromFlags()));
  std::string md = absl::StrFormat(
      "Odometry against the true poses, scans at %d x %d; relative errors over segments of %s "
      "m\n\n| drive | method | frames | segments | translation %% | rotation deg/100 m | "
      "per-frame translation m | per-frame rotation deg | ms per scan |\n"
      "|---|---|---|---|---|---|---|---|---|\n",
      sensor.height, sensor.width, absl::GetFlag(FLAGS_lengths));
  nlohmann::json rows = nlohmann::json::array();
  // Pooled over drives: segment- and frame-weighted sums per method.
  struct Pool {
    OdometryError sum;
    double seconds = 0;
    int scans = 0;
  };
  std::map<std::string, Pool> pools;
  std::vector<std::string> order;
  tools::ProgressBar bar("odometry", static_cast<int64_t>(drives.size()));
  int done = 0;
  for (ListedDrive& d : drives) {
    bar.Update(done++, d.name);
    if (!d.drive.has_poses()) continue;
    std::vector<PointCloud> clouds;
    for (int f = 0; f < d.drive.num_frames(); ++f) {
      LIDARCAST_ASSIGN_OR_RETURN(const PointCloud scan, d.drive.Scan(f));
      clouds.push_back(projector.Reproject(projector.Project(scan, {false}).range));
    }
    const int threads = absl::GetFlag(FLAGS_threads);
    if (threads < 0) return absl::InvalidArgumentError("--threads must be >= 0");
    for (const MethodResult& r :
         {SessionOdometry(clouds, threads), NewestPairIcp(clouds, threads)}) {
      const OdometryError e = CompareOdometry(d.drive.poses(), r.poses, lengths);
      const double ms = 1e3 * r.seconds / std::max<size_t>(1, clouds.size());
      md += Row(d.name, r.method, e, ms);
      rows.push_back(Json(d.name, r.method, e, ms));
      if (!pools.count(r.method)) order.push_back(r.method);
      Pool& p = pools[r.method];
      p.sum.translation_percent += e.translation_percent * e.segments;
      p.sum.rotation_deg_per_100m += e.rotation_deg_per_100m * e.segments;
      p.sum.segments += e.segments;
      p.sum.frame_translation_m += e.frame_translation_m * e.frames;
      p.sum.frame_rotation_deg += e.frame_rotation_deg * e.frames;
      p.sum.frames += e.frames;
      p.seconds += r.seconds;
      p.scans += static_cast<int>(clouds.size());
    }
  }
  bar.Finish();
  nlohmann::json all = nlohmann::json::array();
  for (const std::string& method : order) {
    const Pool& p = pools[method];
    OdometryError e = p.sum;
    if (e.segments > 0) {
      e.translation_percent /= e.segments;
      e.rotation_deg_per_100m /= e.segments;
    }
    if (e.frames > 0) {
      e.frame_translation_m /= e.frames;
      e.frame_rotation_deg /= e.frames;
    }
    const double ms = 1e3 * p.seconds / std::max(1, p.scans);
    e.frames -= 1;  // Row prints frames + 1: here the motions compared over all drives
    md += Row("**all**", method, e, ms);
    e.frames += 1;
    all.push_back(Json("all", method, e, ms));
  }
  if (rows.empty()) return absl::InvalidArgumentError("no drive of --dataset has poses");
  std::printf("%s", md.c_str());
  const fs::path out = absl::GetFlag(FLAGS_out_dir);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (std::FILE* f = std::fopen((out / "odometry.md").c_str(), "w"); f != nullptr) {
    std::fputs(md.c_str(), f);
    std::fclose(f);
  }
  return tools::WriteJsonFile(out / "odometry.json",
                              {{"drives", rows}, {"all", all}, {"lengths_m", lengths}});
}

}  // namespace
}  // namespace lidarcast

int main(int argc, char** argv) {
  lidarcast::tools::InitTool(
      argc, argv,
      "How well a sensor's scans alone place it: the session odometry and the newest-pair ICP\n"
      "against each drive's true poses (KITTI's relative translation and rotation errors over\n"
      "--lengths, the per-frame motion errors, milliseconds per scan).\n"
      "  lidarcast-odometry --dataset D[:SEQS][,D2...] [--sensor hdl64e] [--out_dir DIR]\n"
      "Writes DIR/odometry.md and DIR/odometry.json.\n" +
          std::string(lidarcast::tools::DriveInputsHelp()));
  return lidarcast::tools::ExitWith(lidarcast::Run());
}
