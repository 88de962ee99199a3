#include "lidarcast/client_tools/load_run_summary.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "lidarcast/client_tools/latency_stats.h"

namespace lidarcast::client {

double MetricDelta(const MetricSums& before, const MetricSums& after, const std::string& name) {
  auto get = [&](const MetricSums& m) {
    auto it = m.find(name);
    return it == m.end() ? 0.0 : it->second;
  };
  return get(after) - get(before);
}

nlohmann::json ServerSideJson(const MetricSums& before, const MetricSums& after) {
  auto delta = [&](const std::string& name) { return MetricDelta(before, after, name); };
  const double batches = delta("lidarcast_batch_size_count");
  nlohmann::json server = {
      {"mean_queue_wait_ms", 1e3 * delta("lidarcast_queue_wait_seconds_sum") /
                                 std::max(1.0, delta("lidarcast_queue_wait_seconds_count"))},
      {"mean_inference_ms_per_batch",
       1e3 * delta("lidarcast_inference_seconds_sum") / std::max(1.0, batches)},
      {"mean_batch_size", delta("lidarcast_batch_size_sum") / std::max(1.0, batches)},
      {"batches", batches}};
  // Where a scan's time went, stage by stage (lidarcast_stage_seconds), where measured.
  nlohmann::json stages = nlohmann::json::object();
  for (const char* stage : {"decode", "registration", "window", "candidates", "choice", "encode"}) {
    const std::string labels = absl::StrCat("{stage=\"", stage, "\"}");
    const double n = delta("lidarcast_stage_seconds_count" + labels);
    if (n > 0) stages[stage] = 1e3 * delta("lidarcast_stage_seconds_sum" + labels) / n;
  }
  if (!stages.empty()) server["mean_stage_ms"] = stages;
  return server;
}

LoadRunResult SummarizeLoadRun(const LoadOptions& options, const LoadRunSetup& setup,
                               LoadRunMeasurements measured) {
  const int sensors = setup.sensors;
  const v1::SessionOptions& session = setup.session;
  const double budget_s = options.budget_ms / 1e3;
  LoadCounts& t = measured.counts;
  const LatencySummary lat = Summarize(t.latency);
  int64_t errors = 0;
  for (const auto& [code, n] : t.errors) errors += n;
  nlohmann::json r = {
      {"sensors", sensors},
      {"rate_hz", options.rate},
      {"mode", setup.mode == LoadMode::kUnary ? "unary" : "stream"},
      {"predictor", t.answered_by.empty() ? session.predictor() : t.answered_by},
      {"requested_predictor", session.predictor()},
      {"predictions_unlike_the_sensor", t.sensor_mismatch},
      {"offered_predictions_per_s", sensors * options.rate},
      {"achieved_predictions_per_s", t.measured_predictions / options.duration_s},
      {"sent", t.sent},
      {"answered", t.answered},
      {"unanswered", t.sent - t.answered - t.abandoned},
      {"abandoned", t.abandoned},
      {"disconnects", t.disconnects},
      {"predictions", t.predictions},
      {"warming_up", t.warming},
      {"dropped", t.dropped},
      {"gap_policy", session.gap_policy() == v1::GAP_POLICY_FILL ? "fill" : "rewarm"},
      {"predictions_full_window", t.predictions_full},
      {"predictions_filled_window", t.predictions_filled},
      {"rewarms_after_gap", t.rewarms},
      {"errors", t.errors},
      {"latency", ToJson(lat)},
      {"budget_ms", budget_s * 1e3},
      {"late_share", t.measured_predictions ? double(t.late) / t.measured_predictions : 0.0},
      {"client_cpu_ms_per_request", t.sent ? measured.client_cpu_s * 1e3 / t.sent : 0.0}};
  for (int i = 0; i < sensors; ++i) {
    const SensorCounts& st = t.sensors[i];
    r["per_sensor"].push_back({{"sensor", absl::StrCat(options.sensor_prefix, "-", i)},
                               {"predictions", st.predictions},
                               {"errors", st.errors},
                               {"warming_up", st.warming},
                               {"longest_gap", st.longest_gap},
                               {"reconnects", st.reconnects}});
  }
  if (measured.after.ok() && !measured.before.empty()) {
    r["server"] = ServerSideJson(measured.before, *measured.after);
  }
  LoadRunResult run;
  run.sensors = sensors;
  run.held =
      errors == 0 && t.sent == t.answered + t.abandoned && lat.count > 0 && lat.p99 <= budget_s;
  run.report = std::move(r);
  run.samples = std::move(t.samples);
  return run;
}

}  // namespace lidarcast::client
