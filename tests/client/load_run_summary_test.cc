#include "lidarcast/client_tools/load_run_summary.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <string>

#include "lidarcast/client_tools/load_results.h"
#include "lidarcast/client_tools/load_table.h"

namespace lidarcast::client {
namespace {

LoadOptions Options() {
  LoadOptions o;
  o.rate = 10;
  o.duration_s = 2;
  o.budget_ms = 100;
  o.sensor_prefix = "cam";
  return o;
}

LoadRunSetup RunOf(int sensors) {
  LoadRunSetup s;
  s.sensors = sensors;
  s.session.set_predictor("model");
  s.session.set_gap_policy(v1::GAP_POLICY_FILL);
  return s;
}

// 100 answered predictions of 1 to 100 ms, in no order; every scan sent was answered.
LoadCounts HundredPredictions() {
  LoadCounts c;
  for (int i = 1; i <= 100; ++i) c.latency.push_back(i * 1e-3);
  std::shuffle(c.latency.begin(), c.latency.end(), std::mt19937(3));
  c.sent = c.answered = c.predictions = c.measured_predictions = 100;
  c.late = 0;
  c.sensors.resize(2);
  c.sensors[1].longest_gap = 4;
  c.sensors[1].reconnects = 2;
  return c;
}

TEST(SummarizeLoadRun, RatesPercentilesAndCountsComeFromTheTally) {
  LoadRunMeasurements m;
  m.counts = HundredPredictions();
  m.counts.sent = 104;
  m.counts.abandoned = 3;  // one scan neither answered nor abandoned
  m.counts.late = 10;
  m.counts.dropped = 5;
  m.counts.samples.resize(7);
  m.client_cpu_s = 0.52;
  const LoadRunResult run = SummarizeLoadRun(Options(), RunOf(2), std::move(m));
  const nlohmann::json& r = run.report;
  EXPECT_EQ(run.sensors, 2);
  EXPECT_EQ(run.samples.size(), 7u);
  EXPECT_EQ(r["mode"], "stream");
  EXPECT_EQ(r["predictor"], "model");  // nothing answered with a name: the requested one
  EXPECT_EQ(r["gap_policy"], "fill");
  EXPECT_DOUBLE_EQ(r["offered_predictions_per_s"].get<double>(), 20);
  EXPECT_DOUBLE_EQ(r["achieved_predictions_per_s"].get<double>(), 50);
  EXPECT_EQ(r["unanswered"], 1);
  EXPECT_DOUBLE_EQ(r["latency"]["p50_ms"].get<double>(), 50);
  EXPECT_DOUBLE_EQ(r["latency"]["p90_ms"].get<double>(), 90);
  EXPECT_DOUBLE_EQ(r["latency"]["p99_ms"].get<double>(), 99);
  EXPECT_DOUBLE_EQ(r["latency"]["max_ms"].get<double>(), 100);
  EXPECT_DOUBLE_EQ(r["late_share"].get<double>(), 0.1);
  EXPECT_NEAR(r["client_cpu_ms_per_request"].get<double>(), 5, 1e-9);
  EXPECT_DOUBLE_EQ(r["budget_ms"].get<double>(), 100);
  ASSERT_EQ(r["per_sensor"].size(), 2u);
  EXPECT_EQ(r["per_sensor"][1]["sensor"], "cam-1");
  EXPECT_EQ(r["per_sensor"][1]["longest_gap"], 4);
  EXPECT_EQ(r["per_sensor"][1]["reconnects"], 2);
  EXPECT_FALSE(r.contains("server"));  // /metrics not read
  EXPECT_FALSE(run.held);              // a scan went unanswered
}

TEST(SummarizeLoadRun, HoldsOnlyWithoutErrorsAndWithP99WithinTheBudget) {
  LoadRunMeasurements ok;
  ok.counts = HundredPredictions();
  ok.counts.answered = 98;
  ok.counts.abandoned = 2;
  EXPECT_TRUE(SummarizeLoadRun(Options(), RunOf(2), ok).held);

  LoadRunMeasurements errors = ok;
  errors.counts.errors["UNAVAILABLE"] = 1;
  EXPECT_FALSE(SummarizeLoadRun(Options(), RunOf(2), errors).held);

  LoadOptions tight = Options();
  tight.budget_ms = 98;
  EXPECT_FALSE(SummarizeLoadRun(tight, RunOf(2), ok).held);

  LoadRunMeasurements nothing;
  nothing.counts.sensors.resize(1);
  const LoadRunResult empty = SummarizeLoadRun(Options(), RunOf(1), nothing);
  EXPECT_FALSE(empty.held);  // no latency at all
  EXPECT_DOUBLE_EQ(empty.report["late_share"].get<double>(), 0);
  EXPECT_DOUBLE_EQ(empty.report["client_cpu_ms_per_request"].get<double>(), 0);
}

TEST(ServerSideJson, MeansComeFromTheMetricDeltas) {
  const MetricSums before = {{"lidarcast_batch_size_count", 10},
                             {"lidarcast_batch_size_sum", 20},
                             {"lidarcast_inference_seconds_sum", 1.0},
                             {"lidarcast_queue_wait_seconds_sum", 0.5},
                             {"lidarcast_queue_wait_seconds_count", 20},
                             {"lidarcast_stage_seconds_sum{stage=\"decode\"}", 0.1},
                             {"lidarcast_stage_seconds_count{stage=\"decode\"}", 10}};
  const MetricSums after = {{"lidarcast_batch_size_count", 14},
                            {"lidarcast_batch_size_sum", 32},
                            {"lidarcast_inference_seconds_sum", 1.2},
                            {"lidarcast_queue_wait_seconds_sum", 0.9},
                            {"lidarcast_queue_wait_seconds_count", 40},
                            {"lidarcast_stage_seconds_sum{stage=\"decode\"}", 0.16},
                            {"lidarcast_stage_seconds_count{stage=\"decode\"}", 30},
                            {"lidarcast_stage_seconds_sum{stage=\"encode\"}", 1}};
  EXPECT_DOUBLE_EQ(MetricDelta(before, after, "lidarcast_batch_size_count"), 4);
  EXPECT_DOUBLE_EQ(MetricDelta(before, after, "absent"), 0);
  const nlohmann::json s = ServerSideJson(before, after);
  EXPECT_DOUBLE_EQ(s["batches"].get<double>(), 4);
  EXPECT_DOUBLE_EQ(s["mean_batch_size"].get<double>(), 3);
  EXPECT_NEAR(s["mean_inference_ms_per_batch"].get<double>(), 50, 1e-9);
  EXPECT_NEAR(s["mean_queue_wait_ms"].get<double>(), 20, 1e-9);
  ASSERT_TRUE(s.contains("mean_stage_ms"));
  EXPECT_NEAR(s["mean_stage_ms"]["decode"].get<double>(), 3, 1e-9);
  EXPECT_FALSE(s["mean_stage_ms"].contains("encode"));  // no count: not measured
  EXPECT_FALSE(ServerSideJson({}, {}).contains("mean_stage_ms"));

  LoadRunMeasurements m;
  m.counts = HundredPredictions();
  m.before = before;
  m.after = after;
  EXPECT_EQ(SummarizeLoadRun(Options(), RunOf(2), m).report["server"], s);
  m.after = absl::UnavailableError("gone");
  EXPECT_FALSE(SummarizeLoadRun(Options(), RunOf(2), m).report.contains("server"));
}

TEST(LoadTable, RowsShowTheRunItsErrorsDropsAndTheServer) {
  LoadRunMeasurements m;
  m.counts = HundredPredictions();
  m.counts.errors["UNAVAILABLE"] = 2;
  m.counts.dropped = 3;
  m.counts.predictions_full = 90;
  m.counts.predictions_filled = 10;
  m.counts.rewarms = 1;
  m.before = {{"lidarcast_batch_size_count", 1}};
  m.after = MetricSums{{"lidarcast_batch_size_count", 5}, {"lidarcast_batch_size_sum", 10}};
  const LoadRunResult run = SummarizeLoadRun(Options(), RunOf(2), m);
  EXPECT_EQ(LoadTableHeader(),
            "sensors   offered  achieved   p50 ms   p90 ms   p99 ms   max ms     late  unansw "
            "errkind\n");
  EXPECT_EQ(LoadTableRows(run),
            "      2      20.0      50.0     50.0     90.0     99.0    100.0     0.0%       0 "
            "      1 MISSED\n"
            "        errors UNAVAILABLE: 2\n"
            "        dropped 3 scans (gap policy fill): predictions 90 from full windows, 10 "
            "from filled ones, 1 warm-ups after a gap\n"
            "        server: queue wait 0.0 ms, inference 0.0 ms per batch, batch size 2.50\n");
}

TEST(LoadResultsJson, DescribesTheServerAndGivesTheCapacityOnlyForASweep) {
  v1::ModelInfo info;
  info.set_model_path("m.lcm");
  info.mutable_sensor()->set_height(16);
  info.mutable_sensor()->set_width(128);
  info.set_device("cpu");
  info.set_max_batch_size(8);
  LoadRuns all;
  all.runs.push_back({{"sensors", 1}});
  all.capacity = 4;
  LoadOptions options = Options();
  const nlohmann::json once = LoadResultsJson(options, "host:1", info, all);
  EXPECT_EQ(once["target"], "host:1");
  EXPECT_EQ(once["model"], "m.lcm");
  EXPECT_EQ(once["sensor"], "16x128");
  EXPECT_EQ(once["max_batch_size"], 8);
  EXPECT_EQ(once["runs"], all.runs);
  EXPECT_FALSE(once.contains("capacity_sensors"));
  options.sweep = true;
  EXPECT_EQ(LoadResultsJson(options, "host:1", info, all)["capacity_sensors"], 4);
}

}  // namespace
}  // namespace lidarcast::client
