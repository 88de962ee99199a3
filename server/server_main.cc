// lidarcast-server: the gRPC prediction service. See docs/SERVER.md.
#include <signal.h>

#include <algorithm>
#include <optional>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/strings/str_cat.h"
#include "lidarcast/base/allocator_tuning.h"
#include "lidarcast/base/background_thread.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/server/prediction_service.h"
#include "lidarcast/server/structured_log.h"
#include "lidarcast/server_startup/lifecycle.h"
#include "lidarcast/server_startup/listener.h"
#include "lidarcast/server_startup/startup_model.h"

ABSL_FLAG(std::string, address, "0.0.0.0:50051", "gRPC listen address");
ABSL_FLAG(int, metrics_port, 9464, "Port of the Prometheus /metrics endpoint (0: off)");
ABSL_FLAG(std::string, metrics_address, "0.0.0.0", "Address of the /metrics endpoint");
ABSL_FLAG(std::string, model, "models/fusion-hdl64e-64x2048.lcm", "Model file to serve");
ABSL_FLAG(std::string, model_repository, "",
          "A model repository, DIR/NAME/VERSION/model.lcm (with DIR/NAME/config.json for a "
          "model's batching), served instead of --model: new versions load while serving");
ABSL_FLAG(std::string, model_name, "",
          "The repository's default model, for sessions that name neither a model nor a sensor "
          "(empty: the first by name); every model in the repository is served");
ABSL_FLAG(std::string, version_policy, "latest",
          "Which versions serve: latest, all, or specific:N[,M...]; new sessions get the newest");
ABSL_FLAG(int, repository_poll_s, 30,
          "Seconds between scans of --model_repository for new versions (0: only on SIGHUP)");
ABSL_FLAG(int, max_resident_versions, 2,
          "Versions loaded at once at most, those still finishing their windows included (a "
          "swap holds two; at least 2)");
ABSL_FLAG(bool, baselines_only, false,
          "Serve only the baselines (no network; --model still "
          "gives the sensor geometry and P, F)");
ABSL_FLAG(std::string, device, "cpu", "Engine device: cpu, cuda or cuda:N");
ABSL_FLAG(std::string, precision, "auto",
          "fp32, bf16 (CPU with AVX-512 BF16, CUDA), fp16 (CUDA) or auto (bf16 on a CPU with "
          "AVX-512 BF16, else fp32)");
ABSL_FLAG(int, threads, 0, "Intra-op CPU threads of the engine (0: all cores)");
ABSL_FLAG(int, engines, 0,
          "Engine workers taking batches from the queue at once; on CUDA each has its own "
          "stream (0: 1 on the CPU, 2 on CUDA)");
ABSL_FLAG(int, max_batch_size, 0, "Windows per engine call at most (0: 8 on the CPU, 32 on CUDA)");
ABSL_FLAG(int, max_queue_delay_us, -1,
          "How long a window waits for others to join its batch (0: batch what is queued when "
          "an engine frees up; -1: 0 on the CPU, 1000 on CUDA)");
ABSL_FLAG(bool, cuda_graphs, true,
          "CUDA: replay a CUDA graph per batch size, captured at start-up for every padded "
          "batch size up to --max_batch_size");
ABSL_FLAG(int, max_queue_size, 64, "Windows queued at most; more are refused (RESOURCE_EXHAUSTED)");
ABSL_FLAG(int, max_sessions, 1024, "Sensor sessions held at most");
ABSL_FLAG(bool, session_odometry, true,
          "Each session registers its scans as they arrive (its sensor's own odometry) and places "
          "windows without the client's poses by it; false: each such window is registered alone");
ABSL_FLAG(std::string, sensor_mismatch, "warn",
          "Scans unlike the model's sensor (points outside its vertical field of view or range, "
          "more points than pixels): warn (answered with a warning on the Prediction, counted, "
          "logged once per session), refuse (FAILED_PRECONDITION) or off");
ABSL_FLAG(int, session_idle_timeout_s, 300, "PredictNext sessions idle this long are closed");
ABSL_FLAG(int, stream_scan_timeout_ms, 1000,
          "A stream scan not computed within this time gets DEADLINE_EXCEEDED (0: never)");
ABSL_FLAG(int, max_points_per_scan, 500000, "Points per scan at most");
ABSL_FLAG(int, max_message_bytes, 32 << 20, "Largest gRPC message received or sent");
ABSL_FLAG(std::string, tls_cert, "", "PEM server certificate chain (TLS when set)");
ABSL_FLAG(std::string, tls_key, "", "PEM private key of --tls_cert");
ABSL_FLAG(std::string, tls_client_ca, "",
          "PEM CA bundle; when set, clients must present a certificate it signed (mTLS)");
ABSL_FLAG(int, tls_reload_interval_s, 60,
          "How often the TLS certificate, key and client CA files are checked for a new version");
ABSL_FLAG(std::string, auth_tokens, "",
          "File of bearer tokens, one `IDENTITY TOKEN PREFIX[,PREFIX...]` a line: every call must "
          "then carry `authorization: Bearer TOKEN` and may use only sensor ids with those "
          "prefixes (`*`: any); sessions belong to the identity that opened them");
ABSL_FLAG(uint64_t, max_sequence_jump, 1000000,
          "A scan's sequence number may be at most this far above its session's last one");
ABSL_FLAG(double, gap_tolerance, 0.2,
          "A step between a sensor's scans that is off a whole number of its periods by more than "
          "this fraction of a period is a gap (the window restarts)");
ABSL_FLAG(double, session_log_per_s, 20,
          "Session open/end log lines per second at most (bursts of 5 s worth); the lines held "
          "back are counted in the next one (session_lines_suppressed)");
ABSL_FLAG(int, max_unanswered_per_stream, 4,
          "Scans a stream may have unanswered (queued, computing or unwritten) before the server "
          "stops reading from it");
ABSL_FLAG(int, max_queued_per_sensor, 4,
          "Windows one sensor may have waiting or computing; more are refused "
          "(RESOURCE_EXHAUSTED), so that no sensor fills the shared queue");
ABSL_FLAG(int, max_unwritten_mb_per_stream, 32,
          "Answers one stream may have waiting to be written before the server stops reading "
          "from it (MB)");
ABSL_FLAG(int, max_unwritten_mb, 256,
          "Answers all streams together may have waiting to be written (MB); beyond, new stream "
          "scans are answered RESOURCE_EXHAUSTED instead of computed");
ABSL_FLAG(double, write_stall_timeout_s, 10,
          "A stream whose next answer could not be written for this long (the client reads "
          "nothing) is cancelled with RESOURCE_EXHAUSTED (0: never)");
ABSL_FLAG(int, cpu_cache_mb, 1024,
          "Freed CPU tensor memory the engine keeps for reuse at most (0: no bound); the "
          "warm-up's is released after it");
ABSL_FLAG(int, max_concurrent_streams, 100, "Calls at once per HTTP/2 connection (0: gRPC's)");
ABSL_FLAG(int, keepalive_time_ms, 30000,
          "Ping an idle connection this often, closing it when unanswered (0: off)");
ABSL_FLAG(int, keepalive_timeout_ms, 10000, "How long a keepalive ping may go unanswered");
ABSL_FLAG(int, max_connection_age_s, 0,
          "Close connections after this long so clients reconnect and rebalance (0: never)");
ABSL_FLAG(int, resource_quota_mb, 0,
          "gRPC's memory for its buffers and calls; beyond it new work is refused (0: no limit)");
ABSL_FLAG(double, drain_grace_s, 10, "On SIGTERM/SIGINT: seconds in-flight calls get to finish");
ABSL_FLAG(std::string, log_level, "info", "debug, info, warning or error");

namespace lidarcast::server {
namespace {

absl::StatusOr<ServiceOptions> OptionsFromFlags() {
  ServiceOptions o;
  if (const std::string path = absl::GetFlag(FLAGS_auth_tokens); !path.empty()) {
    LIDARCAST_ASSIGN_OR_RETURN(TokenTable tokens, ReadTokenFile(path));
    o.auth_tokens = std::move(tokens);
  }
  o.max_sequence_jump = std::max<uint64_t>(1, absl::GetFlag(FLAGS_max_sequence_jump));
  o.gap_tolerance = absl::GetFlag(FLAGS_gap_tolerance);
  o.session_log_per_s = absl::GetFlag(FLAGS_session_log_per_s);
  o.max_unanswered_per_stream = std::max(1, absl::GetFlag(FLAGS_max_unanswered_per_stream));
  o.max_queued_per_sensor = std::max(1, absl::GetFlag(FLAGS_max_queued_per_sensor));
  o.max_unwritten_bytes_per_stream =
      int64_t{std::max(1, absl::GetFlag(FLAGS_max_unwritten_mb_per_stream))} << 20;
  o.max_unwritten_bytes = int64_t{std::max(1, absl::GetFlag(FLAGS_max_unwritten_mb))} << 20;
  o.write_stall_timeout_ms =
      static_cast<int>(std::max(0.0, absl::GetFlag(FLAGS_write_stall_timeout_s) * 1000));
  o.cpu_cache_bytes = static_cast<size_t>(std::max(0, absl::GetFlag(FLAGS_cpu_cache_mb))) << 20;
  o.model_path = absl::GetFlag(FLAGS_model);
  o.precision = absl::GetFlag(FLAGS_precision);
  o.max_points_per_scan =
      static_cast<size_t>(std::max(1, absl::GetFlag(FLAGS_max_points_per_scan)));
  o.max_sessions = std::max(1, absl::GetFlag(FLAGS_max_sessions));
  o.session_odometry = absl::GetFlag(FLAGS_session_odometry);
  LIDARCAST_ASSIGN_OR_RETURN(o.sensor_mismatch.mode,
                             ParseSensorMismatchMode(absl::GetFlag(FLAGS_sensor_mismatch)));
  o.session_idle_timeout_s = std::max(1, absl::GetFlag(FLAGS_session_idle_timeout_s));
  o.stream_scan_timeout_ms = std::max(0, absl::GetFlag(FLAGS_stream_scan_timeout_ms));
  o.batcher = BatcherOptionsFor(absl::GetFlag(FLAGS_device), absl::GetFlag(FLAGS_max_batch_size),
                                absl::GetFlag(FLAGS_max_queue_delay_us),
                                absl::GetFlag(FLAGS_max_queue_size), absl::GetFlag(FLAGS_engines));
  if (const std::string dir = absl::GetFlag(FLAGS_model_repository); !dir.empty()) {
    o.repository.dir = dir;
    o.repository.model = absl::GetFlag(FLAGS_model_name);
    LIDARCAST_ASSIGN_OR_RETURN(o.repository.policy,
                               ParseVersionPolicy(absl::GetFlag(FLAGS_version_policy)));
    o.repository.max_resident_versions = absl::GetFlag(FLAGS_max_resident_versions);
    o.repository_poll_s = std::max(0, absl::GetFlag(FLAGS_repository_poll_s));
    o.model_path = dir;
  }
  return o;
}

// The flags this binary reads itself: the engine's, the listeners' and the drain's (the
// service's: OptionsFromFlags).
struct ServerMainOptions {
  std::string log_level = "info";
  EngineFlags engine;
  bool baselines_only = false;
  ListenerOptions listener;
  TlsFiles tls;
  std::string metrics_address = "0.0.0.0";
  int metrics_port = 9464;
  std::string auth_tokens;
};

ServerMainOptions ServerMainOptionsFromFlags() {
  ServerMainOptions o;
  o.log_level = absl::GetFlag(FLAGS_log_level);
  o.engine.device = absl::GetFlag(FLAGS_device);
  o.engine.threads = absl::GetFlag(FLAGS_threads);
  o.engine.cuda_graphs = absl::GetFlag(FLAGS_cuda_graphs);
  o.baselines_only = absl::GetFlag(FLAGS_baselines_only);
  o.listener.address = absl::GetFlag(FLAGS_address);
  o.listener.max_message_bytes = absl::GetFlag(FLAGS_max_message_bytes);
  o.listener.max_concurrent_streams = absl::GetFlag(FLAGS_max_concurrent_streams);
  o.listener.keepalive_time_ms = absl::GetFlag(FLAGS_keepalive_time_ms);
  o.listener.keepalive_timeout_ms = absl::GetFlag(FLAGS_keepalive_timeout_ms);
  o.listener.max_connection_age_s = absl::GetFlag(FLAGS_max_connection_age_s);
  o.listener.resource_quota_mb = absl::GetFlag(FLAGS_resource_quota_mb);
  o.listener.drain_grace_s = absl::GetFlag(FLAGS_drain_grace_s);
  o.tls.cert = absl::GetFlag(FLAGS_tls_cert);
  o.tls.key = absl::GetFlag(FLAGS_tls_key);
  o.tls.client_ca = absl::GetFlag(FLAGS_tls_client_ca);
  o.tls.reload_interval_s = absl::GetFlag(FLAGS_tls_reload_interval_s);
  o.metrics_address = absl::GetFlag(FLAGS_metrics_address);
  o.metrics_port = absl::GetFlag(FLAGS_metrics_port);
  o.auth_tokens = absl::GetFlag(FLAGS_auth_tokens);
  return o;
}

int Fail(const absl::Status& status) {
  LogEvent(LogLevel::kError, "startup_failed", {{"error", status.ToString()}});
  return 1;
}

void LogServing(const ServerMainOptions& flags, const ServiceOptions& options,
                const ModelMetadata& metadata, const Engine* serving, int bound_port) {
  LogEvent(LogLevel::kInfo, "serving",
           {{"address", flags.listener.address},
            {"port", std::to_string(bound_port)},
            {"metrics_port", std::to_string(flags.metrics_port)},
            {"model", options.model_path},
            {"device", serving ? serving->device() : "none"},
            {"device_name", serving ? serving->device_name() : "none"},
            {"precision", serving ? serving->precision() : "none"},
            {"network", serving ? serving->network_path() : "none"},
            {"engines", std::to_string(options.batcher.workers)},
            {"max_batch_size", std::to_string(options.batcher.max_batch_size)},
            {"max_queue_delay_us", std::to_string(options.batcher.max_queue_delay_us)},
            {"sensor", absl::StrCat(metadata.sensor.name, " ", metadata.sensor.height, "x",
                                    metadata.sensor.width)}});
}

int Run() {
  sigset_t signals = BlockServerSignals();
  const ServerMainOptions flags = ServerMainOptionsFromFlags();
  LogLevel level;
  if (!ParseLogLevel(flags.log_level, &level)) {
    return Fail(absl::InvalidArgumentError("--log_level is debug, info, warning or error"));
  }
  SetMinLogLevel(level);
  absl::StatusOr<ServiceOptions> parsed_options = OptionsFromFlags();
  if (!parsed_options.ok()) return Fail(parsed_options.status());
  ServiceOptions options = std::move(*parsed_options);
  const EngineOptions eo = EngineOptionsFor(flags.engine, options);
  absl::StatusOr<StartupModel> served = LoadStartupModel(eo, flags.baselines_only, &options);
  if (!served.ok()) return Fail(served.status());
  const ModelMetadata& metadata = served->metadata;
  ModelLabels labels{options.model_path,
                     metadata.sensor.name,
                     served->repository ? eo.device
                     : served->engine   ? served->engine->device()
                                        : "none",
                     options.precision,
                     metadata.network.past_frames,
                     metadata.network.future_frames()};
  ServerMetrics metrics(labels);
  absl::StatusOr<std::unique_ptr<ServiceState>> state = ServiceState::Create(
      options, served->engine.get(), metadata, &metrics, std::move(served->loader));
  if (!state.ok()) return Fail(state.status());
  PredictionService service(state->get());
  absl::StatusOr<std::unique_ptr<prometheus::Exposer>> exposer =
      StartMetricsEndpoint(flags.metrics_address, flags.metrics_port, &metrics);
  if (!exposer.ok()) return Fail(exposer.status());
  absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> credentials =
      ServerCredentialsFor(flags.tls);
  if (!credentials.ok()) return Fail(credentials.status());
  std::optional<grpc::ResourceQuota> quota;
  int bound_port = 0;
  absl::StatusOr<std::unique_ptr<grpc::Server>> server =
      StartGrpcServer(flags.listener, *credentials, &service, &quota, &bound_port);
  if (!server.ok()) return Fail(server.status());
  (*server)->GetHealthCheckService()->SetServingStatus(true);
  {
    // Held no longer than the log line: a version held is never unloaded.
    const ModelVersions* versions = (*state)->models().model(0).versions.get();
    const std::shared_ptr<const ModelVersion> serving = versions ? versions->Default() : nullptr;
    LogServing(flags, options, metadata, serving ? serving->engine : nullptr, bound_port);
  }

  int signal_number = 0;
  // A new version's load and warm-up (SIGHUP) run here, in the background: this thread has
  // nothing else to do but wait for signals and drain.
  RunThisThreadInTheBackground();
  while (sigwait(&signals, &signal_number) == 0 && signal_number == SIGHUP) {
    ReloadModelsAndTokens(flags.auth_tokens, served->repository, state->get());
  }
  DrainServer(flags.listener.drain_grace_s, signal_number, server->get(), state->get());
  return 0;
}

}  // namespace
}  // namespace lidarcast::server

int main(int argc, char** argv) {
  lidarcast::TuneAllocatorForWindows();
  absl::SetProgramUsageMessage(
      "lidarcast-server: streams predicted LiDAR scans over gRPC.\n"
      "  lidarcast-server [--model models/fusion-hdl64e-64x2048.lcm] [--address 0.0.0.0:50051]\n"
      "  lidarcast-server --model_repository DIR [--model_name NAME] [--version_policy latest]\n"
      "                   [--metrics_port 9464] [--flagfile server.flags]\n"
      "Flags can come from a file with --flagfile (one --name=value per line). SIGTERM drains;\n"
      "SIGHUP re-reads --auth_tokens and scans --model_repository.");
  absl::ParseCommandLine(argc, argv);
  return lidarcast::server::Run();
}
