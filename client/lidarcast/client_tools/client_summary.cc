#include "lidarcast/client_tools/client_summary.h"

#include <cmath>
#include <cstdio>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/json_output.h"
#include "lidarcast/client_tools/latency_stats.h"

namespace lidarcast::client {
namespace {

const char* GapPolicyName(const v1::SessionOptions& session) {
  return session.gap_policy() == v1::GAP_POLICY_FILL ? "fill" : "rewarm";
}

}  // namespace

std::string ChamferTable(const std::map<int, std::vector<double>>& by_step, const char* title,
                         const char* key, nlohmann::json* summary) {
  if (by_step.empty()) return "";
  std::string out =
      absl::StrFormat("\n%s\n%-6s %10s %10s %8s\n", title, "step", "CD mean", "CD std", "samples");
  for (const auto& [step, values] : by_step) {
    double mean = 0, var = 0;
    for (double v : values) mean += v / values.size();
    for (double v : values) var += (v - mean) * (v - mean) / values.size();
    absl::StrAppendFormat(&out, "%-6d %10.4f %10.4f %8zu\n", step, mean, std::sqrt(var),
                          values.size());
    (*summary)[key][std::to_string(step)] = {
        {"mean_m2", mean}, {"std_m2", std::sqrt(var)}, {"samples", values.size()}};
  }
  return out;
}

nlohmann::json ClientSummaryJson(const ClientToolOptions& options, const std::string& target,
                                 const v1::SessionOptions& session, int frames, double seconds,
                                 const OnlineResults& results) {
  return {{"target", target},
          {"sequence", options.sequence},
          {"predictor", results.answered_by.empty() ? session.predictor() : results.answered_by},
          {"requested_predictor", session.predictor()},
          {"sensor_mismatch", results.sensor_mismatch},
          {"frames", frames},
          {"answered", results.answered},
          {"predictions", results.predictions},
          {"warming_up", results.warming},
          {"dropped", results.dropped},
          {"gap_policy", GapPolicyName(session)},
          {"predictions_filled_window", results.filled_predictions},
          {"rewarms_after_gap", results.rewarms},
          {"errors", results.errors},
          {"seconds", seconds},
          {"latency", ToJson(Summarize(results.latency))},
          {"server_total", ToJson(Summarize(results.server_total))},
          {"inference", ToJson(Summarize(results.inference))}};
}

std::string ClientSummaryText(const v1::SessionOptions& session, int frames,
                              const OnlineResults& results) {
  const LatencySummary lat = Summarize(results.latency);
  std::string out = absl::StrFormat(
      "answered %d of %d scans: %d predictions, %d warming up, %zu kinds of error\n",
      results.answered, frames, results.predictions, results.warming, results.errors.size());
  absl::StrAppendFormat(&out, "latency  p50 %.1f ms  p99 %.1f ms  max %.1f ms (send to answer)\n",
                        lat.p50 * 1e3, lat.p99 * 1e3, lat.max * 1e3);
  for (const auto& [what, n] : results.errors) {
    absl::StrAppendFormat(&out, "  error x%d: %s\n", n, what);
  }
  for (const auto& [reason, n] : results.sensor_mismatch) {
    absl::StrAppendFormat(
        &out, "  answers flagged unlike the model's sensor (%s) x%d: they may be wrong\n", reason,
        n);
  }
  if (results.dropped > 0) {
    absl::StrAppendFormat(&out,
                          "dropped %d scans (gap policy %s): %d predictions from filled windows, "
                          "%d warm-ups after a gap\n",
                          results.dropped, GapPolicyName(session), results.filled_predictions,
                          results.rewarms);
  }
  return out;
}

absl::Status ClientOutcome(int frames, const OnlineResults& results, absl::Status closed) {
  if (results.write_failed) {
    return absl::DataLossError("some prediction files could not be written");
  }
  if (results.answered != frames) {
    return absl::DataLossError(absl::StrCat(frames - results.answered, " scans got no answer"));
  }
  return closed;
}

absl::Status ReportClientSummary(const ClientToolOptions& options, const std::string& target,
                                 const v1::SessionOptions& session, int frames,
                                 StreamedDrive streamed) {
  const OnlineResults& results = streamed.results;
  nlohmann::json summary =
      ClientSummaryJson(options, target, session, frames, streamed.seconds, results);
  std::fputs(
      ChamferTable(results.chamfer_by_step, "windows of sent scans only", "chamfer", &summary)
          .c_str(),
      stdout);
  std::fputs(
      ChamferTable(results.chamfer_filled_by_step, "windows with filled inputs (--gap_policy fill)",
                   "chamfer_filled_window", &summary)
          .c_str(),
      stdout);
  std::fputs(ClientSummaryText(session, frames, results).c_str(), stdout);
  if (const std::string json_path = SummaryJsonPath(options); !json_path.empty()) {
    LIDARCAST_RETURN_IF_ERROR(tools::WriteJsonFile(json_path, summary));
  }
  return ClientOutcome(frames, results, std::move(streamed.closed));
}

}  // namespace lidarcast::client
