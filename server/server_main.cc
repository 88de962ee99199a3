// lidarcast-server: the gRPC prediction service. See docs/SERVER.md.
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/resource_quota.h>
#include <grpcpp/security/server_credentials.h>
#include <grpcpp/security/tls_certificate_provider.h>
#include <grpcpp/security/tls_credentials_options.h>
#include <prometheus/exposer.h>
#include <signal.h>

#include <cstdio>
#include <optional>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "lidarcast/base/allocator_tuning.h"
#include "lidarcast/base/background_thread.h"
#include "lidarcast/base/file_util.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/network/model_file.h"
#include "lidarcast/predict/cuda_forward.h"
#include "lidarcast/predict/engine.h"
#include "lidarcast/server/prediction_service.h"
#include "lidarcast/server/structured_log.h"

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

// TLS through gRPC's file-watching provider: a certificate, key or CA replaced on disk is served
// within --tls_reload_interval_s, without a restart (rotation).
absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> Credentials() {
  const std::string cert = absl::GetFlag(FLAGS_tls_cert), key = absl::GetFlag(FLAGS_tls_key),
                    ca = absl::GetFlag(FLAGS_tls_client_ca);
  if (cert.empty() && key.empty() && ca.empty()) return grpc::InsecureServerCredentials();
  if (cert.empty() || key.empty()) {
    return absl::InvalidArgumentError("TLS needs both --tls_cert and --tls_key");
  }
  for (const std::string& path : {cert, key, ca}) {
    if (path.empty()) continue;
    if (absl::StatusOr<std::string> pem = ReadFileBytes(path); !pem.ok()) return pem.status();
  }
  const int interval = std::max(1, absl::GetFlag(FLAGS_tls_reload_interval_s));
  auto provider = std::make_shared<grpc::experimental::FileWatcherCertificateProvider>(
      key, cert, ca, static_cast<unsigned int>(interval));
  grpc::experimental::TlsServerCredentialsOptions options(provider);
  options.watch_identity_key_cert_pairs();
  if (!ca.empty()) {
    options.watch_root_certs();
    options.set_cert_request_type(GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
  } else {
    options.set_cert_request_type(GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
  }
  return grpc::experimental::TlsServerCredentials(options);
}

absl::StatusOr<TokenTable> ReadTokenFile(const std::string& path) {
  LIDARCAST_ASSIGN_OR_RETURN(std::string text, ReadFileBytes(path));
  return TokenTable::Parse(text);
}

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
  // GPUs batch for throughput: a millisecond of waiting is 1% of a 10 Hz sensor's period and
  // lets windows that arrive together share a graph launch; CPUs gain nothing from waiting.
  const bool cuda = absl::StartsWith(absl::GetFlag(FLAGS_device), "cuda");
  const int batch = absl::GetFlag(FLAGS_max_batch_size);
  const int delay = absl::GetFlag(FLAGS_max_queue_delay_us);
  const int engines = absl::GetFlag(FLAGS_engines);
  o.batcher.max_batch_size = batch > 0 ? batch : (cuda ? 32 : 8);
  o.batcher.max_queue_delay_us = delay >= 0 ? delay : (cuda ? 1000 : 0);
  o.batcher.max_queue_size = std::max(1, absl::GetFlag(FLAGS_max_queue_size));
  o.batcher.workers = engines > 0 ? engines : (cuda ? 2 : 1);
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

// The flags this binary reads itself: the engine's, the listener's and the drain's (the
// service's: OptionsFromFlags; TLS: Credentials).
struct ServerMainOptions {
  std::string log_level = "info";
  std::string device = "cpu";
  int threads = 0;
  bool cuda_graphs = true;
  bool baselines_only = false;
  std::string address = "0.0.0.0:50051";
  std::string metrics_address = "0.0.0.0";
  int metrics_port = 9464;
  int max_message_bytes = 32 << 20;
  int max_concurrent_streams = 100;
  int keepalive_time_ms = 30000;
  int keepalive_timeout_ms = 10000;
  int max_connection_age_s = 0;
  int resource_quota_mb = 0;
  double drain_grace_s = 10;
  std::string auth_tokens;
};

ServerMainOptions ServerMainOptionsFromFlags() {
  ServerMainOptions o;
  o.log_level = absl::GetFlag(FLAGS_log_level);
  o.device = absl::GetFlag(FLAGS_device);
  o.threads = absl::GetFlag(FLAGS_threads);
  o.cuda_graphs = absl::GetFlag(FLAGS_cuda_graphs);
  o.baselines_only = absl::GetFlag(FLAGS_baselines_only);
  o.address = absl::GetFlag(FLAGS_address);
  o.metrics_address = absl::GetFlag(FLAGS_metrics_address);
  o.metrics_port = absl::GetFlag(FLAGS_metrics_port);
  o.max_message_bytes = absl::GetFlag(FLAGS_max_message_bytes);
  o.max_concurrent_streams = absl::GetFlag(FLAGS_max_concurrent_streams);
  o.keepalive_time_ms = absl::GetFlag(FLAGS_keepalive_time_ms);
  o.keepalive_timeout_ms = absl::GetFlag(FLAGS_keepalive_timeout_ms);
  o.max_connection_age_s = absl::GetFlag(FLAGS_max_connection_age_s);
  o.resource_quota_mb = absl::GetFlag(FLAGS_resource_quota_mb);
  o.drain_grace_s = absl::GetFlag(FLAGS_drain_grace_s);
  o.auth_tokens = absl::GetFlag(FLAGS_auth_tokens);
  return o;
}

int Fail(const absl::Status& status) {
  LogEvent(LogLevel::kError, "startup_failed", {{"error", status.ToString()}});
  return 1;
}

// SIGTERM, SIGINT and SIGHUP, blocked here so that WaitForDrainSignal takes them by sigwait;
// every thread started later inherits the mask.
sigset_t BlockServerSignals() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  return signals;
}

EngineOptions EngineOptionsFor(const ServerMainOptions& flags, const ServiceOptions& options) {
  EngineOptions eo;
  eo.device = flags.device;
  eo.precision = options.precision;
  eo.threads = flags.threads;
  eo.cuda_streams = options.batcher.workers;
  eo.cuda_graphs = flags.cuda_graphs;
  eo.max_batch_size = options.batcher.max_batch_size;
  for (int64_t b : CapturedBatchSizes(eo.max_batch_size)) {
    eo.warm_batch_sizes.push_back(static_cast<int>(b));
  }
  return eo;
}

// What the service serves: an engine loaded here, a repository's loader, or (--baselines_only)
// the model file's metadata alone.
struct ServedModel {
  std::unique_ptr<Engine> engine;
  ModelMetadata metadata;
  ModelLoader loader;
  bool repository = false;
};

absl::StatusOr<ServedModel> LoadServedModel(const ServerMainOptions& flags, const EngineOptions& eo,
                                            ServiceOptions* options) {
  ServedModel served;
  served.repository = !options->repository.dir.empty();
  if (served.repository) {
    if (flags.baselines_only) {
      return absl::InvalidArgumentError("--baselines_only serves no repository");
    }
    LIDARCAST_ASSIGN_OR_RETURN(served.metadata, PeekRepositoryMetadata(options->repository));
    served.loader = [eo](const std::string& path) -> absl::StatusOr<std::unique_ptr<Engine>> {
      LIDARCAST_ASSIGN_OR_RETURN(std::unique_ptr<Engine> e, Engine::Load(path, eo));
      if (const std::string error = e->cuda_graph_error(); !error.empty()) {
        LogEvent(LogLevel::kWarning, "cuda_graphs_off", {{"error", error}, {"model", path}});
      }
      return e;
    };
  } else if (flags.baselines_only) {
    LIDARCAST_ASSIGN_OR_RETURN(served.metadata, ReadModelMetadata(options->model_path));
  } else {
    LIDARCAST_ASSIGN_OR_RETURN(served.engine, Engine::Load(options->model_path, eo));
    if (const std::string error = served.engine->cuda_graph_error(); !error.empty()) {
      LogEvent(LogLevel::kWarning, "cuda_graphs_off", {{"error", error}});
    }
    served.metadata = served.engine->metadata();
    options->precision = served.engine->precision();
  }
  return served;
}

// The Prometheus /metrics endpoint, or none with --metrics_port 0.
absl::StatusOr<std::unique_ptr<prometheus::Exposer>> StartMetricsEndpoint(
    const ServerMainOptions& flags, ServerMetrics* metrics) {
  std::unique_ptr<prometheus::Exposer> exposer;
  if (const int port = flags.metrics_port; port > 0) {
    try {
      exposer =
          std::make_unique<prometheus::Exposer>(absl::StrCat(flags.metrics_address, ":", port));
    } catch (const std::exception& e) {
      return absl::UnavailableError(absl::StrCat("metrics port ", port, ": ", e.what()));
    }
    exposer->RegisterCollectable(metrics->registry());
  }
  return exposer;
}

// The gRPC server on --address with the connection flags; `quota` must outlive it.
absl::StatusOr<std::unique_ptr<grpc::Server>> StartGrpcServer(
    const ServerMainOptions& flags, const std::shared_ptr<grpc::ServerCredentials>& credentials,
    PredictionService* service, std::optional<grpc::ResourceQuota>* quota, int* bound_port) {
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(flags.address, credentials, bound_port);
  builder.SetMaxReceiveMessageSize(flags.max_message_bytes);
  builder.SetMaxSendMessageSize(flags.max_message_bytes);
  if (const int n = flags.max_concurrent_streams; n > 0) {
    builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS, n);
  }
  if (const int ms = flags.keepalive_time_ms; ms > 0) {
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, ms);
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS,
                               std::max(1, flags.keepalive_timeout_ms));
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  }
  // Clients' keepalive pings (the client library's: 30 s) are welcome down to 10 s apart; by
  // default gRPC counts pings more often than every 5 minutes without data as abuse.
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10000);
  if (const int s = flags.max_connection_age_s; s > 0) {
    builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_MS, s * 1000);
    builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_GRACE_MS,
                               static_cast<int>(flags.drain_grace_s * 1000));
  }
  if (const int mb = flags.resource_quota_mb; mb > 0) {
    quota->emplace("lidarcast-server");
    (*quota)->Resize(static_cast<size_t>(mb) << 20);
    builder.SetResourceQuota(**quota);
  }
  builder.RegisterService(service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || *bound_port == 0) {
    return absl::UnavailableError(absl::StrCat("cannot listen on ", flags.address));
  }
  return server;
}

void LogServing(const ServerMainOptions& flags, const ServiceOptions& options,
                const ModelMetadata& metadata, const Engine* serving, int bound_port) {
  LogEvent(LogLevel::kInfo, "serving",
           {{"address", flags.address},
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

// SIGHUP: scans the model repository and re-reads the token file (a bad one is refused and the
// tokens in use stay).
void ReloadOnHangup(const ServerMainOptions& flags, bool repository, ServiceState* state) {
  if (repository) {
    absl::StatusOr<std::string> changed = state->ReloadModels();
    LogEvent(changed.ok() ? LogLevel::kInfo : LogLevel::kError, "model_repository_scanned",
             {{"changes", changed.ok() ? *changed : changed.status().ToString()}});
  }
  const std::string& path = flags.auth_tokens;
  if (path.empty()) return;
  absl::StatusOr<TokenTable> tokens = ReadTokenFile(path);
  if (tokens.ok() && tokens->empty()) {
    tokens = absl::InvalidArgumentError(path + " has no token (that would turn tokens off)");
  }
  if (!tokens.ok()) {
    LogEvent(LogLevel::kError, "tokens_not_reloaded", {{"error", tokens.status().ToString()}});
    return;
  }
  state->authoriser().ReplaceTokens(std::move(*tokens));
  LogEvent(LogLevel::kInfo, "tokens_reloaded", {{"file", path}});
}

// Refuses new calls, lets in-flight ones finish within --drain_grace_s, then cancels them.
void Drain(const ServerMainOptions& flags, int signal_number, grpc::Server* server,
           ServiceState* state) {
  LogEvent(LogLevel::kInfo, "draining",
           {{"signal", signal_number == SIGTERM ? "SIGTERM" : "SIGINT"},
            {"grace_s", absl::StrCat(flags.drain_grace_s)}});
  server->GetHealthCheckService()->SetServingStatus(false);
  const auto grace = std::chrono::system_clock::now() +
                     std::chrono::milliseconds(static_cast<int64_t>(flags.drain_grace_s * 1000));
  server->Shutdown(grace);
  state->batcher().Stop();
  LogEvent(LogLevel::kInfo, "stopped", {});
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
  const EngineOptions eo = EngineOptionsFor(flags, options);
  absl::StatusOr<ServedModel> served = LoadServedModel(flags, eo, &options);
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
      StartMetricsEndpoint(flags, &metrics);
  if (!exposer.ok()) return Fail(exposer.status());
  absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> credentials = Credentials();
  if (!credentials.ok()) return Fail(credentials.status());
  std::optional<grpc::ResourceQuota> quota;
  int bound_port = 0;
  absl::StatusOr<std::unique_ptr<grpc::Server>> server =
      StartGrpcServer(flags, *credentials, &service, &quota, &bound_port);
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
    ReloadOnHangup(flags, served->repository, state->get());
  }
  Drain(flags, signal_number, server->get(), state->get());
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
