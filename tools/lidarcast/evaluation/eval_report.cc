#include "lidarcast/evaluation/eval_report.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "absl/strings/str_format.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/json_output.h"
#include "lidarcast/evaluation/eval_tables.h"
#include "lidarcast/predict/fused_predictor.h"

namespace lidarcast {

namespace fs = std::filesystem;

RgbImage ChamferBoxPlot(const std::vector<std::string>& methods,
                        const std::map<std::string, MethodStats>& stats, int steps) {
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

absl::Status WriteEvalReport(const EvalOptions& options, const EvalSetup& setup,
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
                          MeanOf(results.stats.at(kModelMethod).range_loss),
                          MeanOf(results.stats.at(kModelMethod).mask_loss));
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

}  // namespace lidarcast
