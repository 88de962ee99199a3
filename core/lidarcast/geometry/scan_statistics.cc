#include "lidarcast/geometry/scan_statistics.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/file_util.h"
#include "lidarcast/base/status_macros.h"

namespace lidarcast {

ScanStatistics ComputeScanStatistics(const std::vector<PointCloud>& scans,
                                     const RangeProjector& projector) {
  ScanStatistics s;
  const int h = projector.height(), w = projector.width();
  s.scans = static_cast<int>(scans.size());
  s.row_occupancy.assign(h, 0.0);
  s.range_edges_m = {0, 5, 10, 20, 40, 80};
  s.range_share.assign(s.range_edges_m.size(), 0.0);
  s.intensity_share.assign(10, 0.0);
  std::vector<float> ranges;
  int64_t intensities = 0;
  for (const PointCloud& scan : scans) {
    s.returns_per_scan += static_cast<double>(scan.size());
    for (float i : scan.intensity) {
      s.intensity_share[std::clamp(static_cast<int>(i * 10.0f), 0, 9)] += 1;
      ++intensities;
    }
    const std::vector<float> range = projector.Project(scan, {false}).range;
    for (int r = 0; r < h; ++r) {
      for (int c = 0; c < w; ++c) {
        const float v = range[static_cast<size_t>(r) * w + c];
        if (!(v > 0)) continue;
        s.row_occupancy[r] += 1;
        ranges.push_back(v);
      }
    }
  }
  if (scans.empty()) return s;
  s.returns_per_scan /= static_cast<double>(scans.size());
  for (double& r : s.row_occupancy) r /= static_cast<double>(w) * scans.size();
  s.occupancy = static_cast<double>(ranges.size()) / (static_cast<double>(h) * w * scans.size());
  for (float v : ranges) {
    size_t bin = std::upper_bound(s.range_edges_m.begin(), s.range_edges_m.end(), v) -
                 s.range_edges_m.begin();
    s.range_share[bin == 0 ? 0 : bin - 1] += 1;
  }
  if (!ranges.empty()) {
    for (double& r : s.range_share) r /= static_cast<double>(ranges.size());
    std::sort(ranges.begin(), ranges.end());
    s.range_p50_m = ranges[ranges.size() / 2];
    s.range_p90_m = ranges[ranges.size() * 9 / 10];
  }
  if (intensities > 0) {
    for (double& i : s.intensity_share) i /= static_cast<double>(intensities);
  }
  return s;
}

std::vector<ScanCheck> CompareScanStatistics(const ScanStatistics& real, const ScanStatistics& sim,
                                             const ScanTolerances& t) {
  std::vector<ScanCheck> checks;
  auto add = [&](std::string name, double value, double limit) {
    checks.push_back({std::move(name), value, limit, value <= limit});
  };
  double rows = 0;
  const size_t n = std::min(real.row_occupancy.size(), sim.row_occupancy.size());
  for (size_t r = 0; r < n; ++r) rows += std::abs(real.row_occupancy[r] - sim.row_occupancy[r]);
  add("row occupancy, mean |real - sim|", n > 0 ? rows / n : 1.0, t.row_occupancy_mean_abs);
  add("pixel occupancy, |real - sim|", std::abs(real.occupancy - sim.occupancy), t.occupancy_abs);
  add("returns per scan, |sim / real - 1|",
      real.returns_per_scan > 0 ? std::abs(sim.returns_per_scan / real.returns_per_scan - 1) : 1,
      t.returns_rel);
  for (size_t b = 0; b < std::min(real.range_share.size(), sim.range_share.size()); ++b) {
    const bool last = b + 1 == real.range_edges_m.size();
    add(absl::StrCat("share of ranges in [", real.range_edges_m[b], ", ",
                     last ? std::string("inf") : absl::StrCat(real.range_edges_m[b + 1]),
                     ") m, |real - sim|"),
        std::abs(real.range_share[b] - sim.range_share[b]), t.range_share_abs);
  }
  add("90th percentile of range, |sim / real - 1|",
      real.range_p90_m > 0 ? std::abs(sim.range_p90_m / real.range_p90_m - 1) : 1, t.range_p90_rel);
  double tv = 0;
  for (size_t b = 0; b < std::min(real.intensity_share.size(), sim.intensity_share.size()); ++b)
    tv += std::abs(real.intensity_share[b] - sim.intensity_share[b]);
  add("intensity histogram, total variation", tv / 2, t.intensity_total_variation);
  return checks;
}

std::string ScanStatisticsToJson(const ScanStatistics& s) {
  return nlohmann::json{{"scans", s.scans},
                        {"returns_per_scan", s.returns_per_scan},
                        {"occupancy", s.occupancy},
                        {"row_occupancy", s.row_occupancy},
                        {"range_edges_m", s.range_edges_m},
                        {"range_share", s.range_share},
                        {"range_p50_m", s.range_p50_m},
                        {"range_p90_m", s.range_p90_m},
                        {"intensity_share", s.intensity_share}}
      .dump(1);
}

absl::StatusOr<ScanStatistics> ScanStatisticsFromJson(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object())
    return absl::InvalidArgumentError("scan statistics: not a JSON object");
  ScanStatistics s;
  try {
    s.scans = j.at("scans").get<int>();
    s.returns_per_scan = j.at("returns_per_scan").get<double>();
    s.occupancy = j.at("occupancy").get<double>();
    s.row_occupancy = j.at("row_occupancy").get<std::vector<double>>();
    s.range_edges_m = j.at("range_edges_m").get<std::vector<double>>();
    s.range_share = j.at("range_share").get<std::vector<double>>();
    s.range_p50_m = j.at("range_p50_m").get<double>();
    s.range_p90_m = j.at("range_p90_m").get<double>();
    s.intensity_share = j.at("intensity_share").get<std::vector<double>>();
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("scan statistics: ", e.what()));
  }
  if (s.range_share.size() != s.range_edges_m.size())
    return absl::InvalidArgumentError("scan statistics: one range share per bin edge");
  return s;
}

absl::StatusOr<ScanStatistics> ReadScanStatistics(const std::filesystem::path& path) {
  LIDARCAST_ASSIGN_OR_RETURN(std::string text, ReadFileBytes(path));
  absl::StatusOr<ScanStatistics> stats = ScanStatisticsFromJson(text);
  if (!stats.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(path.string(), ": ", stats.status().message()));
  }
  return stats;
}

absl::Status WriteScanStatistics(const std::filesystem::path& path, const ScanStatistics& stats) {
  return WriteFileBytes(path, ScanStatisticsToJson(stats) + "\n");
}

}  // namespace lidarcast
