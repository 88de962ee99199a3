// lidarcast-compare-scans: do simulated scans look like real ones? Row occupancy, range and
// intensity histograms and returns per scan of two KITTI-layout sequences (or of one against
// stored statistics), checked against stated tolerances, with both range images side by side.
#include <cstdio>
#include <nlohmann/json.hpp>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/json_output.h"
#include "lidarcast/cli/progress_bar.h"
#include "lidarcast/cli/sensor_flags.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/geometry/scan_statistics.h"
#include "lidarcast/io/kitti_sequence.h"
#include "lidarcast/viz/render.h"

ABSL_FLAG(std::string, real, "", "Dataset root of the real scans (KITTI layout)");
ABSL_FLAG(std::string, real_sequence, "00", "Sequence of the real scans");
ABSL_FLAG(std::string, real_stats, "",
          "Instead of --real: statistics written before (real_stats.json of an earlier run)");
ABSL_FLAG(std::string, sim, "", "Dataset root of the simulated scans (required)");
ABSL_FLAG(std::string, sim_sequence, "00", "Sequence of the simulated scans");
ABSL_FLAG(int, frames, 20, "Scans per side at most, spread evenly over the sequence");
ABSL_FLAG(std::string, out_dir, "compare-out",
          "table.md, compare.json, real_stats.json, sim_stats.json, side_by_side.png");

namespace lidarcast {
namespace {

namespace fs = std::filesystem;

absl::StatusOr<std::vector<PointCloud>> ReadScans(const fs::path& root, const std::string& id,
                                                  int frames, const char* label) {
  LIDARCAST_ASSIGN_OR_RETURN(KittiSequence seq, KittiSequence::Open(root, id));
  const int n = std::min(frames, seq.num_frames());
  std::vector<PointCloud> scans;
  tools::ProgressBar bar(label, n);
  for (int i = 0; i < n; ++i) {
    LIDARCAST_ASSIGN_OR_RETURN(PointCloud c, seq.Scan(i * seq.num_frames() / n));
    scans.push_back(std::move(c));
    bar.Update(i + 1);
  }
  bar.Finish();
  if (scans.empty()) return absl::InvalidArgumentError(absl::StrCat(root.string(), ": no scans"));
  return scans;
}

absl::Status Run() {
  if (absl::GetFlag(FLAGS_sim).empty())
    return absl::InvalidArgumentError("--sim is required (see --help)");
  if (absl::GetFlag(FLAGS_real).empty() == absl::GetFlag(FLAGS_real_stats).empty())
    return absl::InvalidArgumentError("give one of --real and --real_stats");
  LIDARCAST_ASSIGN_OR_RETURN(SensorConfig sensor, tools::SensorFromFlags());
  LIDARCAST_ASSIGN_OR_RETURN(RangeProjector projector, RangeProjector::Create(sensor));
  const int frames = std::max(1, absl::GetFlag(FLAGS_frames));
  const fs::path out = absl::GetFlag(FLAGS_out_dir);
  std::error_code ec;
  fs::create_directories(out, ec);

  ScanStatistics real;
  std::vector<float> real_image;
  if (!absl::GetFlag(FLAGS_real).empty()) {
    LIDARCAST_ASSIGN_OR_RETURN(
        std::vector<PointCloud> scans,
        ReadScans(absl::GetFlag(FLAGS_real), absl::GetFlag(FLAGS_real_sequence), frames, "real"));
    real = ComputeScanStatistics(scans, projector);
    real_image = projector.Project(scans.front(), {false}).range;
  } else {
    LIDARCAST_ASSIGN_OR_RETURN(real, ReadScanStatistics(absl::GetFlag(FLAGS_real_stats)));
  }
  LIDARCAST_ASSIGN_OR_RETURN(
      std::vector<PointCloud> sim_scans,
      ReadScans(absl::GetFlag(FLAGS_sim), absl::GetFlag(FLAGS_sim_sequence), frames, "sim"));
  const ScanStatistics sim = ComputeScanStatistics(sim_scans, projector);
  if (real.row_occupancy.size() != sim.row_occupancy.size())
    return absl::InvalidArgumentError("the real statistics were taken at another image height");
  const std::vector<ScanCheck> checks = CompareScanStatistics(real, sim);

  std::string md = absl::StrFormat(
      "Real (%d scans) against simulated (%d scans), %d x %d range images\n\n"
      "| statistic | real | simulated |\n|---|---|---|\n",
      real.scans, sim.scans, sensor.height, sensor.width);
  absl::StrAppendFormat(&md, "| returns per scan | %.0f | %.0f |\n", real.returns_per_scan,
                        sim.returns_per_scan);
  absl::StrAppendFormat(&md, "| pixel occupancy | %.3f | %.3f |\n", real.occupancy, sim.occupancy);
  absl::StrAppendFormat(&md, "| range p50 / p90 [m] | %.1f / %.1f | %.1f / %.1f |\n",
                        real.range_p50_m, real.range_p90_m, sim.range_p50_m, sim.range_p90_m);
  for (size_t b = 0; b < real.range_share.size(); ++b)
    absl::StrAppendFormat(&md, "| ranges from %.0f m | %.3f | %.3f |\n", real.range_edges_m[b],
                          real.range_share[b], sim.range_share[b]);
  for (size_t b = 0; b < real.intensity_share.size(); ++b)
    absl::StrAppendFormat(&md, "| intensity [%.1f, %.1f) | %.3f | %.3f |\n", b / 10.0,
                          (b + 1) / 10.0, real.intensity_share[b], sim.intensity_share[b]);
  md += "\n| row | real | simulated |\n|---|---|---|\n";
  for (size_t r = 0; r < real.row_occupancy.size(); ++r)
    absl::StrAppendFormat(&md, "| %d | %.2f | %.2f |\n", static_cast<int>(r), real.row_occupancy[r],
                          sim.row_occupancy[r]);
  md += "\n| check | value | limit | pass |\n|---|---|---|---|\n";
  nlohmann::json jchecks = nlohmann::json::array();
  int failed = 0;
  for (const ScanCheck& c : checks) {
    absl::StrAppendFormat(&md, "| %s | %.3f | %.3f | %s |\n", c.name, c.value, c.limit,
                          c.pass ? "yes" : "NO");
    jchecks.push_back({{"name", c.name}, {"value", c.value}, {"limit", c.limit}, {"pass", c.pass}});
    failed += c.pass ? 0 : 1;
  }
  std::printf("%s", md.c_str());
  std::FILE* f = std::fopen((out / "table.md").c_str(), "w");
  if (f != nullptr) std::fputs(md.c_str(), f), std::fclose(f);
  LIDARCAST_RETURN_IF_ERROR(WriteScanStatistics(out / "real_stats.json", real));
  LIDARCAST_RETURN_IF_ERROR(WriteScanStatistics(out / "sim_stats.json", sim));
  // Side by side: the first real scan's range image above the first simulated one's.
  const std::vector<float> sim_image = projector.Project(sim_scans.front(), {false}).range;
  std::vector<float> both =
      real_image.empty() ? std::vector<float>(sim_image.size(), -1.0f) : real_image;
  both.insert(both.end(), sim_image.begin(), sim_image.end());
  RangeRenderOptions rr;
  rr.max_range = 60.0f;
  LIDARCAST_RETURN_IF_ERROR(WritePng(out / "side_by_side.png",
                                     RenderRangeImage(both, 2 * sensor.height, sensor.width, rr)));
  LIDARCAST_RETURN_IF_ERROR(tools::WriteJsonFile(
      out / "compare.json", {{"checks", jchecks}, {"failed", failed}, {"passed", failed == 0}}));
  if (failed > 0) {
    return absl::FailedPreconditionError(
        absl::StrCat(failed, " of ", checks.size(), " checks outside their tolerance"));
  }
  return absl::OkStatus();
}

}  // namespace
}  // namespace lidarcast

int main(int argc, char** argv) {
  lidarcast::tools::InitTool(
      argc, argv,
      "Compares simulated scans with real ones: row occupancy, range and intensity histograms,\n"
      "returns per scan, checked against tolerances (exit 1 when any is outside).\n"
      "  lidarcast-compare-scans --real ROOT [--real_sequence 00] --sim ROOT [--sim_sequence 00]\n"
      "  lidarcast-compare-scans --real_stats FILE --sim ROOT\n"
      "Writes table.md, compare.json, real_stats.json, sim_stats.json and side_by_side.png\n"
      "(top: real range image, bottom: simulated; purple near, yellow 60 m and beyond, black no "
      "return).");
  return lidarcast::tools::ExitWith(lidarcast::Run());
}
