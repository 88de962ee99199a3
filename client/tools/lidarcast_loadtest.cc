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

// What the flags of this tool ask for (the connection's, session's and dropper's:
// client_flags.h).
struct LoadOptions {
  std::string dataset;
  int sensors = 4;
  double rate = 10;
  double duration_s = 10;
  double warmup_s = 2;
  int frames_per_sensor = 60;
  std::string mode = "stream";
  double budget_ms = 100;
  std::string metrics_url;
  bool sweep = false;
  int sweep_max = 64;
  std::string json_out = "out/loadtest.json";
  std::string report;
  std::string sensor_prefix = "load";
  double disconnect_every_s = 0;
  DriveOptions drive;
};

LoadOptions LoadOptionsFromFlags() {
  LoadOptions o;
  o.dataset = absl::GetFlag(FLAGS_dataset);
  o.sensors = absl::GetFlag(FLAGS_sensors);
  o.rate = absl::GetFlag(FLAGS_rate);
  o.duration_s = absl::GetFlag(FLAGS_duration_s);
  o.warmup_s = absl::GetFlag(FLAGS_warmup_s);
  o.frames_per_sensor = absl::GetFlag(FLAGS_frames_per_sensor);
  o.mode = absl::GetFlag(FLAGS_mode);
  o.budget_ms = absl::GetFlag(FLAGS_budget_ms);
  o.metrics_url = absl::GetFlag(FLAGS_metrics_url);
  o.sweep = absl::GetFlag(FLAGS_sweep);
  o.sweep_max = absl::GetFlag(FLAGS_sweep_max);
  o.json_out = absl::GetFlag(FLAGS_json_out);
  o.report = absl::GetFlag(FLAGS_report);
  o.sensor_prefix = absl::GetFlag(FLAGS_sensor_prefix);
  o.disconnect_every_s = absl::GetFlag(FLAGS_disconnect_every_s);
  o.drive = tools::DriveOptionsFromFlags();
  return o;
}

struct Tally {
  std::mutex mutex;
  int64_t sent = 0, answered = 0, predictions = 0, warming = 0, late = 0;
  int64_t abandoned = 0, disconnects = 0;  // scans on streams the client dropped on purpose
  // --drop_rate: scans never sent; predictions from complete windows and from filled ones;
  // warm-ups of a window that restarted after a gap.
  int64_t dropped = 0, predictions_full = 0, predictions_filled = 0, rewarms = 0;
  std::map<std::string, int64_t> errors;  // by status code name
  std::string answered_by;                // the answers' predictor (NAME/VERSION for a model)
  int64_t sensor_mismatch = 0;            // answers flagged unlike the model's sensor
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

absl::StatusOr<std::vector<std::vector<v1::Scan>>> LoadSequences(const LoadOptions& options) {
  std::vector<std::vector<v1::Scan>> out;
  for (absl::string_view path : absl::StrSplit(options.dataset, ',', absl::SkipEmpty())) {
    LIDARCAST_ASSIGN_OR_RETURN(std::vector<NamedDrive> drives,
                               OpenDrives(std::string(path), {}, options.drive));
    for (const NamedDrive& d : drives) {
      std::vector<v1::Scan> scans;
      const int n = std::min(d.drive.num_frames(), std::max(2, options.frames_per_sensor));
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
  if (t.answered_by.empty()) t.answered_by = r.prediction().predictor();
  if (r.prediction().sensor_mismatch_size() > 0) ++t.sensor_mismatch;
  st.gap = 0;
  if (scheduled < measure_from) return;
  const double latency = std::chrono::duration<double>(received - scheduled).count();
  t.latency.push_back(latency);
  ++t.measured_predictions;
  if (latency > budget_s) ++t.late;
}

absl::StatusOr<MetricSums> Scrape(const std::string& url) {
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

// What every sensor's sender shares in one run of the load.
struct LoadContext {
  const LoadOptions* options = nullptr;
  Client* client = nullptr;
  const v1::SessionOptions* session = nullptr;
  int sensors = 0;
  int replay = 0;
  int64_t capture_period_us = 0;
  bool unary = false;
  double budget_s = 0;
  Clock::time_point start, measure_from, end;
  std::chrono::microseconds period{0};
  Tally* tally = nullptr;
  std::atomic<int>* unary_in_flight = nullptr;
};

// One simulated sensor: sends its scans open-loop on a stream (re-opened at random with
// --disconnect_every_s) or as unary calls, until the run's end.
class SensorSender {
 public:
  SensorSender(const LoadContext& ctx, const std::vector<v1::Scan>& scans, int sensor)
      : ctx_(ctx),
        scans_(scans),
        s_(sensor),
        id_(absl::StrCat(ctx.options->sensor_prefix, "-", sensor)),
        disconnect_s_(ctx.options->disconnect_every_s),
        rng_(7919 + sensor),
        disconnect_gap_(disconnect_s_ > 0 ? 1 / disconnect_s_ : 1) {}

  void Run() {
    const auto offset = ctx_.period * s_ / ctx_.sensors;  // spread the sensors over the period
    if (!ctx_.unary && !OpenStream()) return;
    Clock::time_point next_disconnect = NextDisconnectAfter(ctx_.start);
    absl::StatusOr<ScanDropper> dropper = ScanDropperFromFlags(s_);
    if (!dropper.ok()) return;  // checked in Main
    for (int64_t k = 0;; ++k) {
      const Clock::time_point when = ctx_.start + offset + k * ctx_.period;
      if (when >= ctx_.end) break;
      std::this_thread::sleep_until(when);
      if (when >= next_disconnect) {
        Disconnect();
        next_disconnect = NextDisconnectAfter(when);
        if (!OpenStream()) return;
      }
      if (dropper->Drop()) {
        std::lock_guard<std::mutex> lock(ctx_.tally->mutex);
        ++ctx_.tally->dropped;
        continue;
      }
      v1::Scan scan = FrameAt(scans_, k + 3 * s_);
      scan.set_sensor_id(id_);
      scan.set_sequence(k + 1);
      // Capture times one sensor period apart, however fast the load sends them.
      scan.set_timestamp_us(k * ctx_.capture_period_us);
      scheduled_[(k + 1) % scheduled_.size()] = when;
      {
        std::lock_guard<std::mutex> lock(ctx_.tally->mutex);
        ++ctx_.tally->sent;
      }
      if (ctx_.unary) {
        SendUnary(std::move(scan), when);
      } else {
        PushOnStream(scan, when);
      }
    }
    Finish();
  }

 private:
  bool OpenStream() {
    SensorStreamOptions so;
    so.sensor_id = id_;
    so.session = *ctx_.session;
    so.replay_scans = ctx_.replay;
    stream_answered_ = std::make_shared<std::atomic<int64_t>>(0);
    stream_sent_ = 0;
    auto opened = SensorStream::Open(
        ctx_.client, so, [this, answered = stream_answered_](const StreamAnswer& a) {
          ++*answered;
          Record(*ctx_.tally, s_, a.response, scheduled_[a.sequence % scheduled_.size()],
                 a.received, ctx_.measure_from, ctx_.budget_s);
        });
    if (!opened.ok()) {
      std::lock_guard<std::mutex> lock(ctx_.tally->mutex);
      ++ctx_.tally->errors[rpc::StatusCodeName(opened.status().code())];
      return false;
    }
    stream_ = std::move(*opened);
    return true;
  }

  // Drops the stream on purpose; the answers still due on it count as abandoned.
  void Disconnect() {
    stream_.reset();  // cancels the call; its reader threads are joined
    std::lock_guard<std::mutex> lock(ctx_.tally->mutex);
    ctx_.tally->abandoned += stream_sent_ - stream_answered_->load();
    ++ctx_.tally->disconnects;
  }

  Clock::time_point NextDisconnectAfter(Clock::time_point t) {
    if (ctx_.unary || disconnect_s_ <= 0) return Clock::time_point::max();
    return t + std::chrono::microseconds(static_cast<int64_t>(disconnect_gap_(rng_) * 1e6));
  }

  void PushOnStream(const v1::Scan& scan, Clock::time_point when) {
    ++stream_sent_;
    if (absl::Status st = stream_->Push(scan); !st.ok()) {
      ++*stream_answered_;
      v1::StreamPredictResponse r;
      r.mutable_error()->set_code(static_cast<int>(st.code()));
      Record(*ctx_.tally, s_, r, when, Clock::now(), ctx_.measure_from, ctx_.budget_s);
    }
  }

  // The call's answer may come after this sender is gone: it holds only the run's context.
  void SendUnary(v1::Scan scan, Clock::time_point when) {
    auto* ctx = new grpc::ClientContext;
    ctx_.client->PrepareContext(ctx, id_);
    auto* req = new v1::PredictNextRequest;
    *req->mutable_scan() = std::move(scan);
    *req->mutable_options() = *ctx_.session;
    auto* resp = new v1::PredictNextResponse;
    ++*ctx_.unary_in_flight;
    const LoadContext* run = &ctx_;
    ctx_.client->stub().async()->PredictNext(
        ctx, req, resp, [run, s = s_, ctx, req, resp, when](const grpc::Status& st) {
          v1::StreamPredictResponse r;
          if (!st.ok()) {
            r.mutable_error()->set_code(static_cast<int>(st.error_code()));
          } else if (resp->has_prediction()) {
            *r.mutable_prediction() = resp->prediction();
          } else {
            *r.mutable_warming_up() = resp->warming_up();
          }
          Record(*run->tally, s, r, when, Clock::now(), run->measure_from, run->budget_s);
          delete ctx;
          delete req;
          delete resp;
          --*run->unary_in_flight;
        });
  }

  // Closes the stream (counting its reconnects) or the unary session.
  void Finish() {
    if (stream_) {
      const int reconnects = stream_->reconnects();
      stream_->Close(std::chrono::seconds(10)).IgnoreError();
      std::lock_guard<std::mutex> lock(ctx_.tally->mutex);
      ctx_.tally->sensors[s_].reconnects = reconnects;
    }
    if (ctx_.unary) {
      v1::CloseSessionRequest close;
      close.set_sensor_id(id_);
      v1::CloseSessionResponse closed;
      grpc::ClientContext ctx;
      ctx_.client->PrepareContext(&ctx, id_);
      ctx_.client->stub().CloseSession(&ctx, close, &closed);
    }
  }

  const LoadContext& ctx_;
  const std::vector<v1::Scan>& scans_;
  const int s_;
  const std::string id_;
  const double disconnect_s_;
  std::mt19937_64 rng_;
  std::exponential_distribution<double> disconnect_gap_;
  std::vector<Clock::time_point> scheduled_ = std::vector<Clock::time_point>(1 << 16);
  // Answers of the current stream, and scans sent on it, for the abandoned count.
  std::shared_ptr<std::atomic<int64_t>> stream_answered_ =
      std::make_shared<std::atomic<int64_t>>(0);
  int64_t stream_sent_ = 0;
  std::unique_ptr<SensorStream> stream_;  // last: its reader uses the members above
};

// The running counts on stderr, every half second until the run's end.
void ShowProgress(Tally& tally, int sensors, Clock::time_point end) {
  while (Clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    std::lock_guard<std::mutex> lock(tally.mutex);
    std::fprintf(
        stderr, "\rloadtest %d sensors: sent %lld answered %lld predictions %lld late %lld   ",
        sensors, static_cast<long long>(tally.sent), static_cast<long long>(tally.answered),
        static_cast<long long>(tally.predictions), static_cast<long long>(tally.late));
  }
  std::fprintf(stderr, "\n");
}

double CpuSeconds(const rusage& u) {
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + (u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

// The server's side from its /metrics before and after: queue wait, batches, stages.
nlohmann::json ServerJson(const MetricSums& before, const MetricSums& after) {
  const double batches = Delta(before, after, "lidarcast_batch_size_count");
  nlohmann::json server = {
      {"mean_queue_wait_ms",
       1e3 * Delta(before, after, "lidarcast_queue_wait_seconds_sum") /
           std::max(1.0, Delta(before, after, "lidarcast_queue_wait_seconds_count"))},
      {"mean_inference_ms_per_batch",
       1e3 * Delta(before, after, "lidarcast_inference_seconds_sum") / std::max(1.0, batches)},
      {"mean_batch_size",
       Delta(before, after, "lidarcast_batch_size_sum") / std::max(1.0, batches)},
      {"batches", batches}};
  // Where a scan's time went, stage by stage (lidarcast_stage_seconds), where measured.
  nlohmann::json stages = nlohmann::json::object();
  for (const char* stage : {"decode", "registration", "window", "candidates", "choice", "encode"}) {
    const std::string labels = absl::StrCat("{stage=\"", stage, "\"}");
    const double n = Delta(before, after, "lidarcast_stage_seconds_count" + labels);
    if (n > 0) {
      stages[stage] = 1e3 * Delta(before, after, "lidarcast_stage_seconds_sum" + labels) / n;
    }
  }
  if (!stages.empty()) server["mean_stage_ms"] = stages;
  return server;
}

// The run's report from its tally, and whether the load held.
Run SummarizeRun(const LoadContext& ctx, const MetricSums& before,
                 const absl::StatusOr<MetricSums>& after, double client_cpu_s, Tally* tally) {
  const LoadOptions& options = *ctx.options;
  const int sensors = ctx.sensors;
  Run run;
  run.sensors = sensors;
  std::lock_guard<std::mutex> lock(tally->mutex);
  const double measured_s = options.duration_s;
  const LatencySummary lat = Summarize(tally->latency);
  int64_t errors = 0;
  for (const auto& [code, n] : tally->errors) errors += n;
  nlohmann::json r = {
      {"sensors", sensors},
      {"rate_hz", options.rate},
      {"mode", ctx.unary ? "unary" : "stream"},
      {"predictor", tally->answered_by.empty() ? ctx.session->predictor() : tally->answered_by},
      {"requested_predictor", ctx.session->predictor()},
      {"predictions_unlike_the_sensor", tally->sensor_mismatch},
      {"offered_predictions_per_s", sensors * options.rate},
      {"achieved_predictions_per_s", tally->measured_predictions / measured_s},
      {"sent", tally->sent},
      {"answered", tally->answered},
      {"unanswered", tally->sent - tally->answered - tally->abandoned},
      {"abandoned", tally->abandoned},
      {"disconnects", tally->disconnects},
      {"predictions", tally->predictions},
      {"warming_up", tally->warming},
      {"dropped", tally->dropped},
      {"gap_policy", ctx.session->gap_policy() == v1::GAP_POLICY_FILL ? "fill" : "rewarm"},
      {"predictions_full_window", tally->predictions_full},
      {"predictions_filled_window", tally->predictions_filled},
      {"rewarms_after_gap", tally->rewarms},
      {"errors", tally->errors},
      {"latency", ToJson(lat)},
      {"budget_ms", ctx.budget_s * 1e3},
      {"late_share",
       tally->measured_predictions ? double(tally->late) / tally->measured_predictions : 0.0},
      {"client_cpu_ms_per_request", tally->sent ? client_cpu_s * 1e3 / tally->sent : 0.0}};
  for (int i = 0; i < sensors; ++i) {
    const Tally::Sensor& st = tally->sensors[i];
    r["per_sensor"].push_back({{"sensor", absl::StrCat(options.sensor_prefix, "-", i)},
                               {"predictions", st.predictions},
                               {"errors", st.errors},
                               {"warming_up", st.warming},
                               {"longest_gap", st.longest_gap},
                               {"reconnects", st.reconnects}});
  }
  if (after.ok() && !before.empty()) r["server"] = ServerJson(before, *after);
  run.held = errors == 0 && tally->sent == tally->answered + tally->abandoned && lat.count > 0 &&
             lat.p99 <= ctx.budget_s;
  run.report = r;
  run.samples = std::move(tally->samples);
  return run;
}

absl::StatusOr<Run> RunLoad(const LoadOptions& options, Client* client,
                            const std::vector<std::vector<v1::Scan>>& sequences, int sensors,
                            const v1::SessionOptions& session, int replay,
                            int64_t capture_period_us) {
  const bool unary = options.mode == "unary";
  if (!unary && options.mode != "stream") {
    return absl::InvalidArgumentError("--mode is stream or unary");
  }
  Tally tally;
  tally.sensors.resize(sensors);
  LIDARCAST_ASSIGN_OR_RETURN(MetricSums before, Scrape(options.metrics_url));
  rusage usage_before{};
  getrusage(RUSAGE_SELF, &usage_before);
  std::atomic<int> unary_in_flight{0};
  LoadContext ctx;
  ctx.options = &options;
  ctx.client = client;
  ctx.session = &session;
  ctx.sensors = sensors;
  ctx.replay = replay;
  ctx.capture_period_us = capture_period_us;
  ctx.unary = unary;
  ctx.budget_s = options.budget_ms / 1e3;
  ctx.start = Clock::now() + std::chrono::milliseconds(200);
  ctx.measure_from =
      ctx.start + std::chrono::microseconds(static_cast<int64_t>(options.warmup_s * 1e6));
  ctx.end =
      ctx.measure_from + std::chrono::microseconds(static_cast<int64_t>(options.duration_s * 1e6));
  ctx.period = std::chrono::microseconds(static_cast<int64_t>(1e6 / options.rate));
  ctx.tally = &tally;
  ctx.unary_in_flight = &unary_in_flight;
  tally.start = ctx.start;
  std::vector<std::thread> senders;
  senders.reserve(sensors);
  for (int s = 0; s < sensors; ++s) {
    senders.emplace_back(
        [&ctx, &sequences, s] { SensorSender(ctx, sequences[s % sequences.size()], s).Run(); });
  }
  std::thread progress([&] { ShowProgress(tally, sensors, ctx.end); });
  for (auto& t : senders) t.join();
  progress.join();
  for (int i = 0; i < 1000 && unary_in_flight.load() > 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  rusage usage_after{};
  getrusage(RUSAGE_SELF, &usage_after);
  absl::StatusOr<MetricSums> after = Scrape(options.metrics_url);
  return SummarizeRun(ctx, before, after, CpuSeconds(usage_after) - CpuSeconds(usage_before),
                      &tally);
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

// Every run of the load: one at --sensors, or the sweep's counts.
struct LoadRuns {
  nlohmann::json runs = nlohmann::json::array();
  LoadReportInput report_input;
  int capacity = 0;  // the most sensors a run held
};

absl::StatusOr<LoadRuns> RunAll(const LoadOptions& options, Client* client,
                                const std::vector<std::vector<v1::Scan>>& sequences,
                                const v1::SessionOptions& session, const v1::ModelInfo& info) {
  std::printf("%7s %9s %9s %8s %8s %8s %8s %8s %7s %7s\n", "sensors", "offered", "achieved",
              "p50 ms", "p90 ms", "p99 ms", "max ms", "late", "unansw", "errkind");
  LoadRuns all;
  auto run_with = [&](int n) -> absl::StatusOr<bool> {
    LIDARCAST_ASSIGN_OR_RETURN(
        Run run, RunLoad(options, client, sequences, n, session, info.past_frames() - 1,
                         session.period_us() > 0 ? session.period_us()
                         : info.period_us() > 0  ? info.period_us()
                                                 : 100000));
    PrintRun(run);
    all.runs.push_back(run.report);
    all.report_input.runs.push_back({run.report, std::move(run.samples)});
    if (run.held) all.capacity = std::max(all.capacity, n);
    return run.held;
  };
  if (!options.sweep) {
    LIDARCAST_RETURN_IF_ERROR(run_with(std::max(1, options.sensors)).status());
    return all;
  }
  // Double until a count misses, then step up from the last count that held.
  int missed = 0;
  for (int n = 1; n <= options.sweep_max; n *= 2) {
    LIDARCAST_ASSIGN_OR_RETURN(bool held, run_with(n));
    if (!held) {
      missed = n;
      break;
    }
  }
  for (int n = all.capacity + 1; missed > 0 && n < missed; ++n) {
    LIDARCAST_ASSIGN_OR_RETURN(bool held, run_with(n));
    if (!held) break;
  }
  return all;
}

// --json_out and, with --report, the HTML report.
absl::Status WriteReports(const LoadOptions& options, const std::string& target,
                          const v1::ModelInfo& info, LoadRuns* all) {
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
      {"runs", all->runs}};
  if (options.sweep) {
    report["capacity_sensors"] = all->capacity;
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

absl::Status Main() {
  const LoadOptions options = LoadOptionsFromFlags();
  LIDARCAST_ASSIGN_OR_RETURN(ClientOptions connection, ClientOptionsFromFlags());
  LIDARCAST_ASSIGN_OR_RETURN(v1::SessionOptions session, SessionOptionsFromFlags());
  if (!(options.rate > 0)) return absl::InvalidArgumentError("--rate must be > 0");
  if (absl::StatusOr<ScanDropper> d = ScanDropperFromFlags(0); !d.ok()) return d.status();
  LIDARCAST_ASSIGN_OR_RETURN(std::unique_ptr<Client> client, Client::Connect(connection));
  LIDARCAST_RETURN_IF_ERROR(client->WaitForReady(std::chrono::seconds(30)));
  LIDARCAST_ASSIGN_OR_RETURN(v1::ModelInfo info, client->GetModelInfo());
  LIDARCAST_ASSIGN_OR_RETURN(std::vector<std::vector<v1::Scan>> sequences, LoadSequences(options));
  LIDARCAST_ASSIGN_OR_RETURN(LoadRuns all, RunAll(options, client.get(), sequences, session, info));
  return WriteReports(options, connection.target, info, &all);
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
