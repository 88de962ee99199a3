// What lidarcast-loadtest leaves behind: the JSON report (--json_out: the server's model and
// device, every run, the capacity of a sweep) and, with --report, the HTML report.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "absl/status/status.h"
#include "lidarcast/client_tools/load_options.h"
#include "lidarcast/client_tools/load_sweep.h"
#include "lidarcast/v1/lidarcast.pb.h"

namespace lidarcast::client {

nlohmann::json LoadResultsJson(const LoadOptions& options, const std::string& target,
                               const v1::ModelInfo& info, const LoadRuns& all);

// Writes both (printing the capacity of a sweep and where the HTML report went).
absl::Status WriteLoadResults(const LoadOptions& options, const std::string& target,
                              const v1::ModelInfo& info, LoadRuns* all);

}  // namespace lidarcast::client
