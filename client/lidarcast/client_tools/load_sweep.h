// Every run of lidarcast-loadtest: one at --sensors, or with --sweep the counts 1, 2, 4, ... up
// to the first that misses the budget, then one by one up from the last count that held.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/client/client.h"
#include "lidarcast/client_tools/load_options.h"
#include "lidarcast/client_tools/loadtest_report.h"
#include "lidarcast/v1/lidarcast.pb.h"

namespace lidarcast::client {

// NOLINTNEXTLINE(bugprone-exception-escape): nlohmann::json members; a failure ends the tool.
struct LoadRuns {
  nlohmann::json runs = nlohmann::json::array();  // each run's entry of the JSON report
  LoadReportInput report_input;
  int capacity = 0;  // the most sensors a run held
};

// Calls `run` with each sensor count the options ask for (it says whether the load held);
// returns the most sensors a run held, 0 when none did.
absl::StatusOr<int> RunSensorCounts(const LoadOptions& options,
                                    const std::function<absl::StatusOr<bool>(int sensors)>& run);

// The runs, each printed as a row of the table on stdout under its header.
absl::StatusOr<LoadRuns> RunLoads(const LoadOptions& options, Client* client,
                                  const std::vector<std::vector<v1::Scan>>& sequences,
                                  const v1::SessionOptions& session, const v1::ModelInfo& info);

}  // namespace lidarcast::client
