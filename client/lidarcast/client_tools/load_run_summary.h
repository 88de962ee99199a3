// A load-test run's entry of the JSON report, from its tally's counts and the server's /metrics
// read before and after it, and whether the load held (no error, every scan answered or
// abandoned, p99 within the budget).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/client_tools/load_options.h"
#include "lidarcast/client_tools/load_tally.h"
#include "lidarcast/client_tools/loadtest_report.h"
#include "lidarcast/client_tools/metrics_scrape.h"
#include "lidarcast/v1/lidarcast.pb.h"

namespace lidarcast::client {

// How one run was set up besides the options: its sensor count, its mode and session.
struct LoadRunSetup {
  int sensors = 0;
  LoadMode mode = LoadMode::kStream;
  v1::SessionOptions session;
  int replay = 0;  // scans a re-opened stream sends again (P - 1)
  int64_t capture_period_us = 0;
};

// What a run measured. `before` is empty when /metrics was not read.
struct LoadRunMeasurements {
  LoadCounts counts;
  MetricSums before;
  absl::StatusOr<MetricSums> after = MetricSums{};
  double client_cpu_s = 0;
};

// NOLINTNEXTLINE(bugprone-exception-escape): nlohmann::json members; a failure ends the tool.
struct LoadRunResult {
  int sensors = 0;
  nlohmann::json report;
  bool held = false;  // p99 within budget and no errors
  std::vector<LoadSample> samples;
};

// How much `name` grew from `before` to `after` (a missing sample counts as 0).
double MetricDelta(const MetricSums& before, const MetricSums& after, const std::string& name);

// The server's side over the run: mean queue wait, inference per batch, batch size, batches and,
// where measured, the mean milliseconds of each stage.
nlohmann::json ServerSideJson(const MetricSums& before, const MetricSums& after);

LoadRunResult SummarizeLoadRun(const LoadOptions& options, const LoadRunSetup& setup,
                               LoadRunMeasurements measured);

}  // namespace lidarcast::client
