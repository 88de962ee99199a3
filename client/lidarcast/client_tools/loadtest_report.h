// lidarcast-loadtest's HTML report: one self-contained page (inline SVG, nothing fetched) with
// latency over time per sensor, the latency histogram against the budget, achieved against
// offered load, errors by code and, for a sweep, p50/p99 against sensors with the capacity.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "absl/status/status.h"

namespace lidarcast::client {

// One answer as the load test saw it.
struct LoadSample {
  int sensor = 0;
  double sent_s = 0;      // scheduled send time, from the run's start
  double latency_ms = 0;  // from the scheduled send time to the answer
  std::string outcome;    // "prediction", "warming_up" or a status code name
};

struct LoadRunRecord {
  nlohmann::json summary;  // the run's entry of the JSON report
  std::vector<LoadSample> samples;
};

// NOLINTNEXTLINE(bugprone-exception-escape): nlohmann::json members; a failure ends the tool.
struct LoadReportInput {
  nlohmann::json header;  // target, model, sensor
  std::vector<LoadRunRecord> runs;
  bool sweep = false;
  int capacity_sensors = 0;
  double budget_ms = 100;
  double warmup_s = 0;
};

std::string RenderLoadReportHtml(const LoadReportInput& input);

// Writes DIR/index.html (the folder is made if missing).
absl::Status WriteLoadReport(const std::filesystem::path& dir, const LoadReportInput& input);

}  // namespace lidarcast::client
