#include "lidarcast/client_tools/latency_stats.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace lidarcast::client {
namespace {

// Nearest-rank percentile of sorted values.
double Percentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return 0;
  const size_t rank = static_cast<size_t>(std::ceil(p / 100.0 * sorted.size()));
  return sorted[std::min(sorted.size() - 1, rank == 0 ? 0 : rank - 1)];
}

}  // namespace

LatencySummary Summarize(std::vector<double> seconds) {
  LatencySummary s;
  s.count = seconds.size();
  if (seconds.empty()) return s;
  std::sort(seconds.begin(), seconds.end());
  s.mean = std::accumulate(seconds.begin(), seconds.end(), 0.0) / seconds.size();
  s.p50 = Percentile(seconds, 50);
  s.p90 = Percentile(seconds, 90);
  s.p99 = Percentile(seconds, 99);
  s.p999 = Percentile(seconds, 99.9);
  s.max = seconds.back();
  return s;
}

nlohmann::json ToJson(const LatencySummary& s) {
  return {{"count", s.count},      {"mean_ms", s.mean * 1e3}, {"p50_ms", s.p50 * 1e3},
          {"p90_ms", s.p90 * 1e3}, {"p99_ms", s.p99 * 1e3},   {"p999_ms", s.p999 * 1e3},
          {"max_ms", s.max * 1e3}};
}

}  // namespace lidarcast::client
