#include "lidarcast/evaluation/eval_tables.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "lidarcast/predict/baselines.h"

namespace lidarcast {

double MeanOf(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / v.size();
}
double StdDevOf(const std::vector<double>& v) {
  const double m = MeanOf(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return v.size() < 2 ? 0 : std::sqrt(s / (v.size() - 1));
}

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
  for (const auto& [m, v] : values) means[m] = MeanOf(v);
  return means;
}

std::string GroupTableHeader(const std::string& group, const std::vector<std::string>& methods,
                             bool against_better) {
  std::string md = absl::StrCat("| ", group, " | windows |");
  for (const auto& m : methods) absl::StrAppend(&md, " ", m, " |");
  if (against_better) md += " model vs the better baseline |";
  md += "\n|---|---|";
  for (size_t i = 0; i < methods.size() + (against_better ? 1 : 0); ++i) md += "---|";
  return md + "\n";
}

double AgainstBetterBaseline(const std::map<std::string, double>& means, const std::string& model) {
  const auto cv = means.find(BaselineName(BaselineKind::kConstantVelocity));
  const auto rt = means.find(BaselineName(BaselineKind::kRayTracing));
  const auto mo = means.find(model);
  if (cv == means.end() || rt == means.end() || mo == means.end()) return std::nan("");
  const double better = std::min(cv->second, rt->second);
  return better > 0 ? 100.0 * (mo->second / better - 1.0) : std::nan("");
}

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

nlohmann::json AppendMethodTable(const EvalOptions& options, const EvalSetup& setup,
                                 const std::string& split_name, int64_t n,
                                 const std::vector<std::string>& methods,
                                 const std::map<std::string, MethodStats>& stats, std::string* md) {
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
    const MethodStats& s = stats.at(m);
    std::vector<double> all;
    nlohmann::json steps = nlohmann::json::array();
    absl::StrAppend(md, "| ", m, " |");
    for (int f = 0; f < future; ++f) {
      all.insert(all.end(), s.full[f].begin(), s.full[f].end());
      absl::StrAppendFormat(md, " %.3f |", MeanOf(s.full[f]));
      steps.push_back({{"step", f + 1},
                       {"mean", MeanOf(s.full[f])},
                       {"std", StdDevOf(s.full[f])},
                       {"samples", s.full[f].size()}});
    }
    if (options.sampled) {
      absl::StrAppendFormat(md, " %.3f (%.3f) | %.3f | %.3f |\n", MeanOf(all), StdDevOf(all),
                            MeanOf(s.sampled32), MeanOf(s.sampled65));
    } else {
      absl::StrAppendFormat(md, " %.3f (%.3f) | - | - |\n", MeanOf(all), StdDevOf(all));
    }
    nlohmann::json row = {{"method", m},
                          {"steps", steps},
                          {"mean", MeanOf(all)},
                          {"std", StdDevOf(all)},
                          {"sampled_32768_mean", MeanOf(s.sampled32)},
                          {"sampled_65536_mean", MeanOf(s.sampled65)}};
    if (m == kModelMethod)
      row["range_loss"] = MeanOf(s.range_loss), row["mask_loss"] = MeanOf(s.mask_loss);
    rows.push_back(row);
  }
  return rows;
}

nlohmann::json AppendDriveTable(const std::vector<EvalDrive>& data,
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
    absl::StrAppendFormat(md, "| %s | %d |", data[q].name, in.size());
    nlohmann::json means = nlohmann::json::object();
    for (const auto& m : methods) {
      const auto it = values.find(m);
      const double v = it == values.end() ? 0.0 : it->second;
      absl::StrAppendFormat(md, " %.3f |", v);
      means[m] = v;
    }
    *md += "\n";
    drives.push_back({{"drive", data[q].name},
                      {"dataset", data[q].root},
                      {"sequence", data[q].id},
                      {"windows", in.size()},
                      {"with_poses", !data[q].poses.empty()},
                      {"mean", means}});
  }
  return drives;
}

nlohmann::json WindowsJson(const std::vector<EvalDrive>& data,
                           const std::vector<WindowRecord>& records) {
  nlohmann::json per_window = nlohmann::json::array();
  for (const WindowRecord& r : records) {
    nlohmann::json chamfer = nlohmann::json::object();
    for (const auto& [m, steps] : r.chamfer) {
      nlohmann::json v = nlohmann::json::array();
      for (double x : steps) v.push_back(std::isfinite(x) ? nlohmann::json(x) : nlohmann::json());
      chamfer[m] = v;
    }
    per_window.push_back({{"drive", data[r.drive].name},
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

}  // namespace lidarcast
