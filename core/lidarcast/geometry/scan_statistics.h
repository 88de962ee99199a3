// What a LiDAR's scans look like in numbers, to tell whether simulated scans resemble real ones:
// how full each range-image row is, how ranges and intensities are spread, returns per scan.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/geometry/point_cloud.h"
#include "lidarcast/geometry/range_projector.h"

namespace lidarcast {

struct ScanStatistics {
  int scans = 0;
  double returns_per_scan = 0;        // points in the raw scans, mean
  double occupancy = 0;               // share of range-image pixels holding a point
  std::vector<double> row_occupancy;  // per row, top first
  std::vector<double> range_edges_m;  // histogram bins [edge i, edge i + 1), last bin open
  std::vector<double> range_share;    // share of pixels' ranges per bin
  double range_p50_m = 0, range_p90_m = 0;
  std::vector<double> intensity_share;  // 10 bins over [0, 1]
};

// Statistics of scans projected by `projector` (closest point per pixel).
ScanStatistics ComputeScanStatistics(const std::vector<PointCloud>& scans,
                                     const RangeProjector& projector);

// How far apart two sets of statistics may be for simulated scans to count as like real ones.
struct ScanTolerances {
  double row_occupancy_mean_abs = 0.10;  // mean over rows of |real - sim|
  double occupancy_abs = 0.06;
  double returns_rel = 0.15;      // |sim / real - 1|
  double range_share_abs = 0.06;  // per range bin
  double range_p90_rel = 0.25;
  double intensity_total_variation = 0.35;  // half the sum of |real - sim| over the bins
};

struct ScanCheck {
  std::string name;
  double value = 0, limit = 0;
  bool pass = false;
};

std::vector<ScanCheck> CompareScanStatistics(const ScanStatistics& real, const ScanStatistics& sim,
                                             const ScanTolerances& tolerances = {});

std::string ScanStatisticsToJson(const ScanStatistics& stats);
absl::StatusOr<ScanStatistics> ScanStatisticsFromJson(const std::string& json_text);
// The same through a JSON file, with errors that name it.
absl::StatusOr<ScanStatistics> ReadScanStatistics(const std::filesystem::path& path);
absl::Status WriteScanStatistics(const std::filesystem::path& path, const ScanStatistics& stats);

}  // namespace lidarcast
