#include "lidarcast/fusion_fit/lodo_report.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "lidarcast/cli/json_output.h"
#include "lidarcast/fusion_fit/fusion_window.h"
#include "lidarcast/geometry/driving_regime.h"

namespace lidarcast {
namespace {

// The per-drive table and the per-step table of all windows of one motion source.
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
    for (int k = 0; k < kFusionFutureFrames; ++k) {
      absl::StrAppendFormat(&md, " %.3f |", all.step_mean[m][k]);
    }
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

}  // namespace

std::string LodoReport(const LodoResults& results, const SensorConfig& sensor,
                       nlohmann::json* report) {
  std::string md = absl::StrFormat(
      "## Leave-one-drive-out, mean Chamfer distance [m^2] over steps 1-%d at %d x %d\n\nEach "
      "drive measured with the selector trained on all the others.\n",
      kFusionFutureFrames, sensor.height, sensor.width);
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
  return md;
}

absl::Status WriteLodoFiles(const std::filesystem::path& out_dir, const std::string& markdown,
                            const nlohmann::json& report) {
  if (!markdown.empty()) {
    std::FILE* f = std::fopen((out_dir / "lodo.md").c_str(), "w");
    if (f != nullptr) std::fputs(markdown.c_str(), f), std::fclose(f);
  }
  return tools::WriteJsonFile(out_dir / "lodo.json", report);
}

}  // namespace lidarcast
