// lidarcast-client's summary of a streamed drive: the per-step Chamfer distances and the
// latencies on stdout, the summary JSON, and whether every scan got its answer and its files.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "lidarcast/client_tools/client_tool_options.h"
#include "lidarcast/client_tools/drive_streaming.h"
#include "lidarcast/client_tools/online_evaluation.h"
#include "lidarcast/v1/lidarcast.pb.h"

namespace lidarcast::client {

// The table of a Chamfer distance per step (mean, standard deviation, samples) under `title`,
// and the same under `key` in `summary`; nothing when `by_step` is empty.
std::string ChamferTable(const std::map<int, std::vector<double>>& by_step, const char* title,
                         const char* key, nlohmann::json* summary);

nlohmann::json ClientSummaryJson(const ClientToolOptions& options, const std::string& target,
                                 const v1::SessionOptions& session, int frames, double seconds,
                                 const OnlineResults& results);

// The lines under the tables: answers, latencies, errors, flagged answers, drops.
std::string ClientSummaryText(const v1::SessionOptions& session, int frames,
                              const OnlineResults& results);

// DATA_LOSS when a file could not be written or a scan got no answer, else how the stream closed.
absl::Status ClientOutcome(int frames, const OnlineResults& results, absl::Status closed);

// Prints the tables and the lines, writes the summary JSON where the options say, and returns
// ClientOutcome.
absl::Status ReportClientSummary(const ClientToolOptions& options, const std::string& target,
                                 const v1::SessionOptions& session, int frames,
                                 StreamedDrive streamed);

}  // namespace lidarcast::client
