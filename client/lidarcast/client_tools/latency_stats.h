// Latency summaries: percentiles of a sample of seconds.
#pragma once

#include <nlohmann/json.hpp>
#include <vector>

namespace lidarcast::client {

struct LatencySummary {
  size_t count = 0;
  double mean = 0, p50 = 0, p90 = 0, p99 = 0, p999 = 0, max = 0;  // seconds
};

LatencySummary Summarize(std::vector<double> seconds);
nlohmann::json ToJson(const LatencySummary& s);  // in milliseconds

}  // namespace lidarcast::client
