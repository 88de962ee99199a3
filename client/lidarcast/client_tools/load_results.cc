#include "lidarcast/client_tools/load_results.h"

#include <cstdio>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/json_output.h"
#include "lidarcast/client_tools/loadtest_report.h"

namespace lidarcast::client {

nlohmann::json LoadResultsJson(const LoadOptions& options, const std::string& target,
                               const v1::ModelInfo& info, const LoadRuns& all) {
  nlohmann::json report = {
      {"target", target},
      {"model", info.model_path()},
      {"sensor", absl::StrCat(info.sensor().height(), "x", info.sensor().width())},
      {"device", info.device()},
      {"device_name", info.device_name()},
      {"precision", info.precision()},
      {"network_path", info.network_path()},
      {"engines", info.engines()},
      {"max_batch_size", info.max_batch_size()},
      {"runs", all.runs}};
  if (options.sweep) report["capacity_sensors"] = all.capacity;
  return report;
}

absl::Status WriteLoadResults(const LoadOptions& options, const std::string& target,
                              const v1::ModelInfo& info, LoadRuns* all) {
  const nlohmann::json report = LoadResultsJson(options, target, info, *all);
  if (options.sweep) {
    std::printf("capacity: %d sensors at %.0f Hz with p99 <= %.0f ms\n", all->capacity,
                options.rate, options.budget_ms);
  }
  LIDARCAST_RETURN_IF_ERROR(tools::WriteJsonFile(options.json_out, report));
  if (const std::string& dir = options.report; !dir.empty()) {
    LoadReportInput& input = all->report_input;
    input.header = {{"target", target},
                    {"model", info.model_path()},
                    {"sensor", report["sensor"]},
                    {"device", absl::StrCat(info.device(), " (", info.device_name(), "), ",
                                            info.precision(), ", ", info.network_path())},
                    {"mode", options.mode},
                    {"rate", absl::StrCat(options.rate, " Hz per sensor")}};
    input.sweep = options.sweep;
    input.capacity_sensors = all->capacity;
    input.budget_ms = options.budget_ms;
    input.warmup_s = options.warmup_s;
    LIDARCAST_RETURN_IF_ERROR(WriteLoadReport(dir, input));
    std::printf("report: %s/index.html\n", dir.c_str());
  }
  return absl::OkStatus();
}

}  // namespace lidarcast::client
