#include "lidarcast/client_tools/load_sweep.h"

#include <algorithm>
#include <cstdio>
#include <utility>

#include "lidarcast/base/status_macros.h"
#include "lidarcast/client_tools/capture_period.h"
#include "lidarcast/client_tools/load_run.h"
#include "lidarcast/client_tools/load_table.h"

namespace lidarcast::client {

absl::StatusOr<int> RunSensorCounts(const LoadOptions& options,
                                    const std::function<absl::StatusOr<bool>(int sensors)>& run) {
  int capacity = 0;
  auto run_at = [&](int n) -> absl::StatusOr<bool> {
    LIDARCAST_ASSIGN_OR_RETURN(bool held, run(n));
    if (held) capacity = std::max(capacity, n);
    return held;
  };
  if (!options.sweep) {
    LIDARCAST_RETURN_IF_ERROR(run_at(std::max(1, options.sensors)).status());
    return capacity;
  }
  // Double until a count misses, then step up from the last count that held.
  int missed = 0;
  for (int n = 1; n <= options.sweep_max; n *= 2) {
    LIDARCAST_ASSIGN_OR_RETURN(bool held, run_at(n));
    if (!held) {
      missed = n;
      break;
    }
  }
  for (int n = capacity + 1; missed > 0 && n < missed; ++n) {
    LIDARCAST_ASSIGN_OR_RETURN(bool held, run_at(n));
    if (!held) break;
  }
  return capacity;
}

absl::StatusOr<LoadRuns> RunLoads(const LoadOptions& options, Client* client,
                                  const std::vector<std::vector<v1::Scan>>& sequences,
                                  const v1::SessionOptions& session, const v1::ModelInfo& info) {
  std::fputs(LoadTableHeader().c_str(), stdout);
  LoadRuns all;
  LoadRunSetup setup;
  setup.session = session;
  setup.replay = info.past_frames() - 1;
  setup.capture_period_us = CapturePeriodUs(session, info);
  LIDARCAST_ASSIGN_OR_RETURN(
      all.capacity, RunSensorCounts(options, [&](int n) -> absl::StatusOr<bool> {
        setup.sensors = n;
        LIDARCAST_ASSIGN_OR_RETURN(LoadRunResult run, RunLoad(options, client, sequences, setup));
        std::fputs(LoadTableRows(run).c_str(), stdout);
        all.runs.push_back(run.report);
        all.report_input.runs.push_back({run.report, std::move(run.samples)});
        return run.held;
      }));
  return all;
}

}  // namespace lidarcast::client
