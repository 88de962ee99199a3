// lidarcast-loadtest: N simulated sensors, each streaming its own sequence at R Hz open-loop.
// Send times are scheduled and latency counts from the scheduled time, so a slow server cannot
// hide its queueing (no coordinated omission). --sweep raises N to find the capacity.
#include <sys/resource.h>

#include <atomic>
#include <cstdio>
#include <map>
#include <mutex>
#include <random>
#include <thread>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "lidarcast/base/allocator_tuning.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/drive_flags.h"
#include "lidarcast/cli/json_output.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/client/sensor_stream.h"
#include "lidarcast/client_tools/client_flags.h"
#include "lidarcast/client_tools/latency_stats.h"
#include "lidarcast/client_tools/loadtest_report.h"
#include "lidarcast/client_tools/metrics_scrape.h"
#include "lidarcast/drive/recorded_drive.h"
#include "lidarcast/rpc/grpc_status.h"

ABSL_FLAG(std::string, dataset, "",
          "Comma-separated dataset roots with sequences/NN (e.g. from lidarcast-sim) or drives (a "
          "KITTI sequence folder, a folder of .pcd or .ply files, a ROS bag); sensors take them "
          "in turn");
ABSL_FLAG(int, sensors, 4, "Simulated sensors (each streams sequence i mod the sequences found)");
ABSL_FLAG(double, rate, 10, "Scans per second per sensor");
ABSL_FLAG(double, duration_s, 10, "Measured seconds (after the warm-up)");
ABSL_FLAG(double, warmup_s, 2, "Seconds sent before measuring");
ABSL_FLAG(int, frames_per_sensor, 60, "Scans loaded per sequence (played forwards and back)");
ABSL_FLAG(std::string, mode, "stream", "stream (StreamPredict) or unary (PredictNext)");
ABSL_FLAG(double, budget_ms, 100, "Latency budget (the 10 Hz period)");
ABSL_FLAG(std::string, metrics_url, "", "Server /metrics URL to read before and after");
ABSL_FLAG(bool, sweep, false, "Raise --sensors (1, 2, 4, ...) until p99 passes the budget");
ABSL_FLAG(int, sweep_max, 64, "Largest sensor count the sweep tries");
ABSL_FLAG(std::string, json_out, "out/loadtest.json",
          "Where the JSON report goes (its folder is made)");
ABSL_FLAG(std::string, report, "",
          "Folder for a self-contained HTML report (index.html): latency over time per sensor, "
          "the latency histogram, achieved against offered, errors; for --sweep, p50/p99 against "
          "sensors");
ABSL_FLAG(std::string, sensor_prefix, "load", "Sensor ids are <prefix>-<i>");
ABSL_FLAG(double, disconnect_every_s, 0,
          "Streams: each sensor drops its stream at random (exponential gaps of this mean) and "
          "opens a new one, as flaky links do; answers still due are counted as abandoned");

namespace lidarcast::client {
namespace {

using Clock = std::chrono::steady_clock;

struct Tally {
  std::mutex mutex;
  int64_t sent = 0, answered = 0, predictions = 0, warming = 0, late = 0;
  int64_t abandoned = 0, disconnects = 0;  // scans on streams the client dropped on purpose
  // --drop_rate: scans never sent; predictions from complete windows and from filled ones;
  // warm-ups of a window that restarted after a gap.
  int64_t dropped = 0, predictions_full = 0, predictions_filled = 0, rewarms = 0;
  std::map<std::string, int64_t> errors;  // by status code name
  std::vector<double> latency;            // predictions scheduled after the warm-up
  Clock::time_point start;                // of the run, for the samples' times
  std::vector<LoadSample> samples;        // every answer, for --report
  int64_t measured_predictions = 0;
  struct Sensor {
    int64_t predictions = 0, errors = 0, warming = 0;
    // After the first prediction: answers in a row that were not predictions (a recovery).
    int64_t gap = 0, longest_gap = 0;
    int reconnects = 0;  // streams re-opened by the client library
  };
  std::vector<Sensor> sensors;
};

// NOLINTNEXTLINE(bugprone-exception-escape): nlohmann::json members; a failure here ends the tool.
struct Run {
  int sensors = 0;
  double seconds = 0;
  nlohmann::json report;
  bool held = false;  // p99 within budget and no errors
  std::vector<LoadSample> samples;
};

absl::StatusOr<std::vector<std::vector<v1::Scan>>> LoadSequences() {
  std::vector<std::vector<v1::Scan>> out;
  const DriveOptions options = tools::DriveOptionsFromFlags();
  for (absl::string_view path :
       absl::StrSplit(absl::GetFlag(FLAGS_dataset), ',', absl::SkipEmpty())) {
    LIDARCAST_ASSIGN_OR_RETURN(std::vector<NamedDrive> drives,
                               OpenDrives(std::string(path), {}, options));
    for (const NamedDrive& d : drives) {
      std::vector<v1::Scan> scans;
      const int n =
          std::min(d.drive.num_frames(), std::max(2, absl::GetFlag(FLAGS_frames_per_sensor)));
      const std::vector<Pose> poses = ScanPosesFromFlags(d.drive);
      for (int i = 0; i < n; ++i) {
        LIDARCAST_ASSIGN_OR_RETURN(PointCloud cloud, d.drive.Scan(i));
        scans.push_back(MakeScan("", 0, 0, cloud));
        if (i < static_cast<int>(poses.size())) SetScanPose(poses[i], &scans.back());
      }
      if (scans.size() < 2) {
        return absl::InvalidArgumentError(absl::StrCat(d.drive.name(), ": ", scans.size(),
                                                       " scans; a sensor replays at least 2"));
      }
      out.push_back(std::move(scans));
    }
  }
  if (out.empty()) return absl::InvalidArgumentError("--dataset is required");
  return out;
}

// Forwards, then backwards, and again: no jump in the scene.
const v1::Scan& FrameAt(const std::vector<v1::Scan>& scans, int64_t k) {
  const int64_t n = static_cast<int64_t>(scans.size());
  const int64_t period = 2 * (n - 1);
  const int64_t i = k % period;
  return scans[i < n ? i : period - i];
}

void Record(Tally& t, int sensor, const v1::StreamPredictResponse& r, Clock::time_point scheduled,
            Clock::time_point received, Clock::time_point measure_from, double budget_s) {
  std::lock_guard<std::mutex> lock(t.mutex);
  ++t.answered;
  Tally::Sensor& st = t.sensors[sensor];
  t.samples.push_back({sensor, std::chrono::duration<double>(scheduled - t.start).count(),
                       1e3 * std::chrono::duration<double>(received - scheduled).count(),
                       r.has_prediction()   ? "prediction"
                       : r.has_warming_up() ? "warming_up"
                       : r.has_error()      ? rpc::StatusCodeName(r.error().code())
                                            : "empty"});
  if (!r.has_prediction()) {
    if (st.predictions > 0) st.longest_gap = std::max(st.longest_gap, ++st.gap);
  }
  if (r.has_warming_up()) {
    ++t.warming;
    ++st.warming;
    if (!r.warming_up().gap().empty()) ++t.rewarms;
    return;
  }
  if (r.has_error()) {
    ++t.errors[rpc::StatusCodeName(r.error().code())];
    ++st.errors;
    return;
  }
  ++t.predictions;
  ++st.predictions;
  ++(r.prediction().filled_inputs() > 0 ? t.predictions_filled : t.predictions_full);
  st.gap = 0;
  if (scheduled < measure_from) return;
  const double latency = std::chrono::duration<double>(received - scheduled).count();
  t.latency.push_back(latency);
  ++t.measured_predictions;
  if (latency > budget_s) ++t.late;
}

absl::StatusOr<MetricSums> Scrape() {
  const std::string url = absl::GetFlag(FLAGS_metrics_url);
  if (url.empty()) return MetricSums{};
  LIDARCAST_ASSIGN_OR_RETURN(std::string text, HttpGet(url));
  return ParsePrometheusText(text);
}

double Delta(const MetricSums& a, const MetricSums& b, const std::string& name) {
  auto get = [&](const MetricSums& m) {
    auto it = m.find(name);
    return it == m.end() ? 0.0 : it->second;
  };
  return get(b) - get(a);
}

absl::StatusOr<Run> RunLoad(Client* client, const std::vector<std::vector<v1::Scan>>& sequences,
                            int sensors, const v1::SessionOptions& session, int replay,
                            int64_t capture_period_us) {
  const double rate = absl::GetFlag(FLAGS_rate);
  const double budget_s = absl::GetFlag(FLAGS_budget_ms) / 1e3;
  const bool unary = absl::GetFlag(FLAGS_mode) == "unary";
  if (!unary && absl::GetFlag(FLAGS_mode) != "stream") {
    return absl::InvalidArgumentError("--mode is stream or unary");
  }
  Tally tally;
  tally.sensors.resize(sensors);
  LIDARCAST_ASSIGN_OR_RETURN(MetricSums before, Scrape());
  rusage usage_before{};
  getrusage(RUSAGE_SELF, &usage_before);
  const Clock::time_point start = Clock::now() + std::chrono::milliseconds(200);
  tally.start = start;
  const Clock::time_point measure_from =
      start + std::chrono::microseconds(static_cast<int64_t>(absl::GetFlag(FLAGS_warmup_s) * 1e6));
  const Clock::time_point end =
      measure_from +
      std::chrono::microseconds(static_cast<int64_t>(absl::GetFlag(FLAGS_duration_s) * 1e6));
  const auto period = std::chrono::microseconds(static_cast<int64_t>(1e6 / rate));
  std::atomic<int> unary_in_flight{0};
  std::vector<std::thread> senders;
  senders.reserve(sensors);
  for (int s = 0; s < sensors; ++s) {
    senders.emplace_back([&, s] {
      const std::string id = absl::StrCat(absl::GetFlag(FLAGS_sensor_prefix), "-", s);
      const auto& scans = sequences[s % sequences.size()];
      const auto offset = period * s / sensors;  // spread the sensors over the period
      std::vector<Clock::time_point> scheduled(1 << 16);
      std::unique_ptr<SensorStream> stream;
      // Answers of the current stream, and scans sent on it, for the abandoned count.
      auto stream_answered = std::make_shared<std::atomic<int64_t>>(0);
      int64_t stream_sent = 0;
      const auto open_stream = [&]() -> bool {
        SensorStreamOptions so;
        so.sensor_id = id;
        so.session = session;
        so.replay_scans = replay;
        stream_answered = std::make_shared<std::atomic<int64_t>>(0);
        stream_sent = 0;
        auto opened =
            SensorStream::Open(client, so, [&, answered = stream_answered](const StreamAnswer& a) {
              ++*answered;
              Record(tally, s, a.response, scheduled[a.sequence % scheduled.size()], a.received,
                     measure_from, budget_s);
            });
        if (!opened.ok()) {
          std::lock_guard<std::mutex> lock(tally.mutex);
          ++tally.errors[rpc::StatusCodeName(opened.status().code())];
          return false;
        }
        stream = std::move(*opened);
        return true;
      };
      if (!unary && !open_stream()) return;
      const double disconnect_s = absl::GetFlag(FLAGS_disconnect_every_s);
      std::mt19937_64 rng(7919 + s);
      std::exponential_distribution<double> disconnect_gap(disconnect_s > 0 ? 1 / disconnect_s : 1);
      const auto next_disconnect_after = [&](Clock::time_point t) {
        if (unary || disconnect_s <= 0) return Clock::time_point::max();
        return t + std::chrono::microseconds(static_cast<int64_t>(disconnect_gap(rng) * 1e6));
      };
      Clock::time_point next_disconnect = next_disconnect_after(start);
      absl::StatusOr<ScanDropper> dropper = ScanDropperFromFlags(s);
      if (!dropper.ok()) return;  // checked in Main
      for (int64_t k = 0;; ++k) {
        const Clock::time_point when = start + offset + k * period;
        if (when >= end) break;
        std::this_thread::sleep_until(when);
        if (when >= next_disconnect) {
          stream.reset();  // cancels the call; its reader threads are joined
          {
            std::lock_guard<std::mutex> lock(tally.mutex);
            tally.abandoned += stream_sent - stream_answered->load();
            ++tally.disconnects;
          }
          next_disconnect = next_disconnect_after(when);
          if (!open_stream()) return;
        }
        if (dropper->Drop()) {
          std::lock_guard<std::mutex> lock(tally.mutex);
          ++tally.dropped;
          continue;
        }
        v1::Scan scan = FrameAt(scans, k + 3 * s);
        scan.set_sensor_id(id);
        scan.set_sequence(k + 1);
        // Capture times one sensor period apart, however fast the load sends them.
        scan.set_timestamp_us(k * capture_period_us);
        scheduled[(k + 1) % scheduled.size()] = when;
        {
          std::lock_guard<std::mutex> lock(tally.mutex);
          ++tally.sent;
        }
        if (!unary) {
          ++stream_sent;
          if (absl::Status st = stream->Push(scan); !st.ok()) {
            ++*stream_answered;
            v1::StreamPredictResponse r;
            r.mutable_error()->set_code(static_cast<int>(st.code()));
            Record(tally, s, r, when, Clock::now(), measure_from, budget_s);
          }
          continue;
        }
        auto* ctx = new grpc::ClientContext;
        client->PrepareContext(ctx, id);
        auto* req = new v1::PredictNextRequest;
        *req->mutable_scan() = std::move(scan);
        *req->mutable_options() = session;
        auto* resp = new v1::PredictNextResponse;
        ++unary_in_flight;
        client->stub().async()->PredictNext(
            ctx, req, resp, [&, s, ctx, req, resp, when](const grpc::Status& st) {
              v1::StreamPredictResponse r;
              if (!st.ok()) {
                r.mutable_error()->set_code(static_cast<int>(st.error_code()));
              } else if (resp->has_prediction()) {
                *r.mutable_prediction() = resp->prediction();
              } else {
                *r.mutable_warming_up() = resp->warming_up();
              }
              Record(tally, s, r, when, Clock::now(), measure_from, budget_s);
              delete ctx;
              delete req;
              delete resp;
              --unary_in_flight;
            });
      }
      if (stream) {
        const int reconnects = stream->reconnects();
        stream->Close(std::chrono::seconds(10)).IgnoreError();
        std::lock_guard<std::mutex> lock(tally.mutex);
        tally.sensors[s].reconnects = reconnects;
      }
      if (unary) {
        v1::CloseSessionRequest close;
        close.set_sensor_id(id);
        v1::CloseSessionResponse closed;
        grpc::ClientContext ctx;
        client->PrepareContext(&ctx, id);
        client->stub().CloseSession(&ctx, close, &closed);
      }
    });
  }
  std::thread progress([&] {
    while (Clock::now() < end) {
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      std::lock_guard<std::mutex> lock(tally.mutex);
      std::fprintf(
          stderr, "\rloadtest %d sensors: sent %lld answered %lld predictions %lld late %lld   ",
          sensors, static_cast<long long>(tally.sent), static_cast<long long>(tally.answered),
          static_cast<long long>(tally.predictions), static_cast<long long>(tally.late));
    }
    std::fprintf(stderr, "\n");
  });
  for (auto& t : senders) t.join();
  progress.join();
  for (int i = 0; i < 1000 && unary_in_flight.load() > 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  rusage usage_after{};
  getrusage(RUSAGE_SELF, &usage_after);
  absl::StatusOr<MetricSums> after = Scrape();

  Run run;
  run.sensors = sensors;
  std::lock_guard<std::mutex> lock(tally.mutex);
  const double measured_s = absl::GetFlag(FLAGS_duration_s);
  const LatencySummary lat = Summarize(tally.latency);
  int64_t errors = 0;
  for (const auto& [code, n] : tally.errors) errors += n;
  const auto cpu = [](const rusage& u) {
    return u.ru_utime.tv_sec + u.ru_stime.tv_sec + (u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
  };
  const double client_cpu_s = cpu(usage_after) - cpu(usage_before);
  nlohmann::json r = {
      {"sensors", sensors},
      {"rate_hz", rate},
      {"mode", unary ? "unary" : "stream"},
      {"predictor", session.predictor()},
      {"offered_predictions_per_s", sensors * rate},
      {"achieved_predictions_per_s", tally.measured_predictions / measured_s},
      {"sent", tally.sent},
      {"answered", tally.answered},
      {"unanswered", tally.sent - tally.answered - tally.abandoned},
      {"abandoned", tally.abandoned},
      {"disconnects", tally.disconnects},
      {"predictions", tally.predictions},
      {"warming_up", tally.warming},
      {"dropped", tally.dropped},
      {"gap_policy", session.gap_policy() == v1::GAP_POLICY_FILL ? "fill" : "rewarm"},
      {"predictions_full_window", tally.predictions_full},
      {"predictions_filled_window", tally.predictions_filled},
      {"rewarms_after_gap", tally.rewarms},
      {"errors", tally.errors},
      {"latency", ToJson(lat)},
      {"budget_ms", budget_s * 1e3},
      {"late_share",
       tally.measured_predictions ? double(tally.late) / tally.measured_predictions : 0.0},
      {"client_cpu_ms_per_request", tally.sent ? client_cpu_s * 1e3 / tally.sent : 0.0}};
  for (int i = 0; i < sensors; ++i) {
    const Tally::Sensor& st = tally.sensors[i];
    r["per_sensor"].push_back({{"sensor", absl::StrCat(absl::GetFlag(FLAGS_sensor_prefix), "-", i)},
                               {"predictions", st.predictions},
                               {"errors", st.errors},
                               {"warming_up", st.warming},
                               {"longest_gap", st.longest_gap},
                               {"reconnects", st.reconnects}});
  }
  if (after.ok() && !before.empty()) {
    const double batches = Delta(before, *after, "lidarcast_batch_size_count");
    r["server"] = {
        {"mean_queue_wait_ms",
         1e3 * Delta(before, *after, "lidarcast_queue_wait_seconds_sum") /
             std::max(1.0, Delta(before, *after, "lidarcast_queue_wait_seconds_count"))},
        {"mean_inference_ms_per_batch",
         1e3 * Delta(before, *after, "lidarcast_inference_seconds_sum") / std::max(1.0, batches)},
        {"mean_batch_size",
         Delta(before, *after, "lidarcast_batch_size_sum") / std::max(1.0, batches)},
        {"batches", batches}};
    // Where a scan's time went, stage by stage (lidarcast_stage_seconds), where measured.
    nlohmann::json stages = nlohmann::json::object();
    for (const char* stage :
         {"decode", "registration", "window", "candidates", "choice", "encode"}) {
      const std::string labels = absl::StrCat("{stage=\"", stage, "\"}");
      const double n = Delta(before, *after, "lidarcast_stage_seconds_count" + labels);
      if (n > 0) {
        stages[stage] = 1e3 * Delta(before, *after, "lidarcast_stage_seconds_sum" + labels) / n;
      }
    }
    if (!stages.empty()) r["server"]["mean_stage_ms"] = stages;
  }
  run.held = errors == 0 && tally.sent == tally.answered + tally.abandoned && lat.count > 0 &&
             lat.p99 <= budget_s;
  run.report = r;
  run.samples = std::move(tally.samples);
  return run;
}

void PrintRun(const Run& run) {
  const nlohmann::json& r = run.report;
  std::printf("%7d %9.1f %9.1f %8.1f %8.1f %8.1f %8.1f %7.1f%% %7lld %7lld %s\n", run.sensors,
              r["offered_predictions_per_s"].get<double>(),
              r["achieved_predictions_per_s"].get<double>(), r["latency"]["p50_ms"].get<double>(),
              r["latency"]["p90_ms"].get<double>(), r["latency"]["p99_ms"].get<double>(),
              r["latency"]["max_ms"].get<double>(), 100 * r["late_share"].get<double>(),
              static_cast<long long>(r["unanswered"].get<int64_t>()),
              static_cast<long long>(r["errors"].size()), run.held ? "held" : "MISSED");
  for (const auto& [code, n] : r["errors"].items()) {
    std::printf("        errors %s: %lld\n", code.c_str(),
                static_cast<long long>(n.get<int64_t>()));
  }
  if (r["dropped"].get<int64_t>() > 0) {
    std::printf(
        "        dropped %lld scans (gap policy %s): predictions %lld from full windows, "
        "%lld from filled ones, %lld warm-ups after a gap\n",
        static_cast<long long>(r["dropped"].get<int64_t>()),
        r["gap_policy"].get<std::string>().c_str(),
        static_cast<long long>(r["predictions_full_window"].get<int64_t>()),
        static_cast<long long>(r["predictions_filled_window"].get<int64_t>()),
        static_cast<long long>(r["rewarms_after_gap"].get<int64_t>()));
  }
  if (r.contains("server")) {
    std::printf(
        "        server: queue wait %.1f ms, inference %.1f ms per batch, batch size %.2f\n",
        r["server"]["mean_queue_wait_ms"].get<double>(),
        r["server"]["mean_inference_ms_per_batch"].get<double>(),
        r["server"]["mean_batch_size"].get<double>());
    if (r["server"].contains("mean_stage_ms")) {
      std::string line;
      for (const auto& [stage, ms] : r["server"]["mean_stage_ms"].items()) {
        absl::StrAppend(&line, line.empty() ? "" : ", ", stage, " ",
                        absl::StrFormat("%.1f", ms.get<double>()));
      }
      std::printf("        server stages, mean ms: %s\n", line.c_str());
    }
  }
}

absl::Status Main() {
  LIDARCAST_ASSIGN_OR_RETURN(ClientOptions options, ClientOptionsFromFlags());
  LIDARCAST_ASSIGN_OR_RETURN(v1::SessionOptions session, SessionOptionsFromFlags());
  if (!(absl::GetFlag(FLAGS_rate) > 0)) return absl::InvalidArgumentError("--rate must be > 0");
  if (absl::StatusOr<ScanDropper> d = ScanDropperFromFlags(0); !d.ok()) return d.status();
  LIDARCAST_ASSIGN_OR_RETURN(std::unique_ptr<Client> client, Client::Connect(options));
  LIDARCAST_RETURN_IF_ERROR(client->WaitForReady(std::chrono::seconds(30)));
  LIDARCAST_ASSIGN_OR_RETURN(v1::ModelInfo info, client->GetModelInfo());
  LIDARCAST_ASSIGN_OR_RETURN(std::vector<std::vector<v1::Scan>> sequences, LoadSequences());

  std::printf("%7s %9s %9s %8s %8s %8s %8s %8s %7s %7s\n", "sensors", "offered", "achieved",
              "p50 ms", "p90 ms", "p99 ms", "max ms", "late", "unansw", "errkind");
  nlohmann::json runs = nlohmann::json::array();
  LoadReportInput report_input;
  int capacity = 0;
  auto run_with = [&](int n) -> absl::StatusOr<bool> {
    LIDARCAST_ASSIGN_OR_RETURN(Run run,
                               RunLoad(client.get(), sequences, n, session, info.past_frames() - 1,
                                       session.period_us() > 0 ? session.period_us()
                                       : info.period_us() > 0  ? info.period_us()
                                                               : 100000));
    PrintRun(run);
    runs.push_back(run.report);
    report_input.runs.push_back({run.report, std::move(run.samples)});
    if (run.held) capacity = std::max(capacity, n);
    return run.held;
  };
  if (!absl::GetFlag(FLAGS_sweep)) {
    LIDARCAST_RETURN_IF_ERROR(run_with(std::max(1, absl::GetFlag(FLAGS_sensors))).status());
  } else {
    // Double until a count misses, then step up from the last count that held.
    int missed = 0;
    for (int n = 1; n <= absl::GetFlag(FLAGS_sweep_max); n *= 2) {
      LIDARCAST_ASSIGN_OR_RETURN(bool held, run_with(n));
      if (!held) {
        missed = n;
        break;
      }
    }
    for (int n = capacity + 1; missed > 0 && n < missed; ++n) {
      LIDARCAST_ASSIGN_OR_RETURN(bool held, run_with(n));
      if (!held) break;
    }
  }
  nlohmann::json report = {
      {"target", options.target},
      {"model", info.model_path()},
      {"sensor", absl::StrCat(info.sensor().height(), "x", info.sensor().width())},
      {"device", info.device()},
      {"device_name", info.device_name()},
      {"precision", info.precision()},
      {"network_path", info.network_path()},
      {"engines", info.engines()},
      {"max_batch_size", info.max_batch_size()},
      {"runs", runs}};
  if (absl::GetFlag(FLAGS_sweep)) {
    report["capacity_sensors"] = capacity;
    std::printf("capacity: %d sensors at %.0f Hz with p99 <= %.0f ms\n", capacity,
                absl::GetFlag(FLAGS_rate), absl::GetFlag(FLAGS_budget_ms));
  }
  LIDARCAST_RETURN_IF_ERROR(tools::WriteJsonFile(absl::GetFlag(FLAGS_json_out), report));
  if (const std::string dir = absl::GetFlag(FLAGS_report); !dir.empty()) {
    report_input.header = {{"target", options.target},
                           {"model", info.model_path()},
                           {"sensor", report["sensor"]},
                           {"device", absl::StrCat(info.device(), " (", info.device_name(), "), ",
                                                   info.precision(), ", ", info.network_path())},
                           {"mode", absl::GetFlag(FLAGS_mode)},
                           {"rate", absl::StrCat(absl::GetFlag(FLAGS_rate), " Hz per sensor")}};
    report_input.sweep = absl::GetFlag(FLAGS_sweep);
    report_input.capacity_sensors = capacity;
    report_input.budget_ms = absl::GetFlag(FLAGS_budget_ms);
    report_input.warmup_s = absl::GetFlag(FLAGS_warmup_s);
    LIDARCAST_RETURN_IF_ERROR(WriteLoadReport(dir, report_input));
    std::printf("report: %s/index.html\n", dir.c_str());
  }
  return absl::OkStatus();
}

}  // namespace
}  // namespace lidarcast::client

int main(int argc, char** argv) {
  lidarcast::TuneAllocatorForWindows();
  lidarcast::tools::InitTool(
      argc, argv,
      "lidarcast-loadtest: open-loop load from N simulated sensors at R Hz.\n"
      "  lidarcast-loadtest --target HOST:PORT --dataset DIR [--sensors 4] [--rate 10]\n"
      "                     [--duration_s 10] [--mode stream|unary] [--metrics_url URL] [--sweep]\n"
      "Latency counts from each scan's scheduled send time. Writes a table and --json_out.\n" +
          std::string(lidarcast::tools::DriveInputsHelp()));
  return lidarcast::tools::ExitWith(lidarcast::client::Main());
}
