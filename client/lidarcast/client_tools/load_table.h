// lidarcast-loadtest's table on stdout: a header, then one row per run (offered and achieved
// predictions per second, latency percentiles, the late share, unanswered scans, kinds of error,
// held or missed) with its errors, drops and the server's side below it.
#pragma once

#include <string>

#include "lidarcast/client_tools/load_run_summary.h"

namespace lidarcast::client {

std::string LoadTableHeader();
std::string LoadTableRows(const LoadRunResult& run);

}  // namespace lidarcast::client
