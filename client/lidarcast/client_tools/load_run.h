// One run of lidarcast-loadtest at a sensor count: a sender thread per sensor for the warm-up
// and the measured seconds, the running counts on stderr, the server's /metrics and the client's
// CPU time before and after, summed up by SummarizeLoadRun.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/client/client.h"
#include "lidarcast/client_tools/load_options.h"
#include "lidarcast/client_tools/load_run_summary.h"
#include "lidarcast/client_tools/metrics_scrape.h"
#include "lidarcast/v1/lidarcast.pb.h"

namespace lidarcast::client {

// The /metrics sums at `url`; none (not an error) when `url` is empty.
absl::StatusOr<MetricSums> ScrapeMetrics(const std::string& url);

// Sensor i replays sequences[i mod their count]. `setup.mode` is taken from `options.mode`.
absl::StatusOr<LoadRunResult> RunLoad(const LoadOptions& options, Client* client,
                                      const std::vector<std::vector<v1::Scan>>& sequences,
                                      LoadRunSetup setup);

}  // namespace lidarcast::client
