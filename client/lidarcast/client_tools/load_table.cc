#include "lidarcast/client_tools/load_table.h"

#include <cstdint>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace lidarcast::client {
namespace {

std::string ServerRows(const nlohmann::json& server) {
  std::string out = absl::StrFormat(
      "        server: queue wait %.1f ms, inference %.1f ms per batch, batch size %.2f\n",
      server["mean_queue_wait_ms"].get<double>(),
      server["mean_inference_ms_per_batch"].get<double>(), server["mean_batch_size"].get<double>());
  if (server.contains("mean_stage_ms")) {
    std::string line;
    for (const auto& [stage, ms] : server["mean_stage_ms"].items()) {
      absl::StrAppend(&line, line.empty() ? "" : ", ", stage, " ",
                      absl::StrFormat("%.1f", ms.get<double>()));
    }
    absl::StrAppendFormat(&out, "        server stages, mean ms: %s\n", line);
  }
  return out;
}

}  // namespace

std::string LoadTableHeader() {
  return absl::StrFormat("%7s %9s %9s %8s %8s %8s %8s %8s %7s %7s\n", "sensors", "offered",
                         "achieved", "p50 ms", "p90 ms", "p99 ms", "max ms", "late", "unansw",
                         "errkind");
}

std::string LoadTableRows(const LoadRunResult& run) {
  const nlohmann::json& r = run.report;
  std::string out = absl::StrFormat(
      "%7d %9.1f %9.1f %8.1f %8.1f %8.1f %8.1f %7.1f%% %7lld %7lld %s\n", run.sensors,
      r["offered_predictions_per_s"].get<double>(), r["achieved_predictions_per_s"].get<double>(),
      r["latency"]["p50_ms"].get<double>(), r["latency"]["p90_ms"].get<double>(),
      r["latency"]["p99_ms"].get<double>(), r["latency"]["max_ms"].get<double>(),
      100 * r["late_share"].get<double>(), static_cast<long long>(r["unanswered"].get<int64_t>()),
      static_cast<long long>(r["errors"].size()), run.held ? "held" : "MISSED");
  for (const auto& [code, n] : r["errors"].items()) {
    absl::StrAppendFormat(&out, "        errors %s: %lld\n", code,
                          static_cast<long long>(n.get<int64_t>()));
  }
  if (r["dropped"].get<int64_t>() > 0) {
    absl::StrAppendFormat(
        &out,
        "        dropped %lld scans (gap policy %s): predictions %lld from full windows, "
        "%lld from filled ones, %lld warm-ups after a gap\n",
        static_cast<long long>(r["dropped"].get<int64_t>()), r["gap_policy"].get<std::string>(),
        static_cast<long long>(r["predictions_full_window"].get<int64_t>()),
        static_cast<long long>(r["predictions_filled_window"].get<int64_t>()),
        static_cast<long long>(r["rewarms_after_gap"].get<int64_t>()));
  }
  if (r.contains("server")) absl::StrAppend(&out, ServerRows(r["server"]));
  return out;
}

}  // namespace lidarcast::client
