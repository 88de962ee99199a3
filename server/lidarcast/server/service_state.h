// What every RPC of the service shares: the model's geometry, the session store, the batcher and
// the metrics, and the steps common to the unary calls and the streams.
#pragma once

#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <memory>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/model/model_metadata.h"
#include "lidarcast/server/batcher.h"
#include "lidarcast/server/caller_identity.h"
#include "lidarcast/server/heap_release.h"
#include "lidarcast/server/log_rate_limiter.h"
#include "lidarcast/server/periodic_thread.h"
#include "lidarcast/server/scan_codec.h"
#include "lidarcast/server/sensor_mismatch.h"
#include "lidarcast/server/served_models.h"
#include "lidarcast/server/server_metrics.h"
#include "lidarcast/server/session_store.h"
#include "lidarcast/server/write_watchdog.h"
#include "lidarcast/v1/lidarcast.pb.h"

namespace lidarcast {
// The engine stays out of this header, so that the request handling compiles without LibTorch.
class Engine;
class EnginePredictor;
}  // namespace lidarcast

namespace lidarcast::server {

struct ServiceOptions {
  std::string model_path;
  std::string precision = "fp32";  // as the engine was loaded
  size_t max_points_per_scan = 500000;
  int max_sessions = 1024;
  // Sessions keep their sensor's odometry (sensor_session.h): windows without the client's poses
  // are placed by it instead of registering each window's scans again.
  bool session_odometry = true;
  int session_idle_timeout_s = 300;  // PredictNext sessions
  // A stream scan whose window has not reached an engine within this time is answered with
  // DEADLINE_EXCEEDED (0: only the stream's own deadline).
  int stream_scan_timeout_ms = 1000;
  // Unanswered scans a stream may have before the server stops reading from it.
  int max_unanswered_per_stream = 4;
  // Bytes of answers one stream may have waiting to be written before the server stops reading
  // from it (one answer always may), and all streams together before new scans are answered with
  // RESOURCE_EXHAUSTED instead of being computed.
  int64_t max_unwritten_bytes_per_stream = int64_t{32} << 20;
  int64_t max_unwritten_bytes = int64_t{256} << 20;
  // A stream whose answer has waited this long to be written (the client reads nothing) is
  // cancelled with RESOURCE_EXHAUSTED (0: never).
  int write_stall_timeout_ms = 10000;
  // How often the housekeeping thread expires idle sessions and cancels stalled streams.
  int housekeeping_period_ms = 250;
  // Windows one sensor session may have queued or computing (RESOURCE_EXHAUSTED beyond).
  int max_queued_per_sensor = 4;
  // A scan's sequence number may jump at most this far past the session's last one.
  uint64_t max_sequence_jump = 1000000;
  // How far (a fraction of the period) a step between scans may be off a whole number of periods
  // before it counts as a gap.
  double gap_tolerance = 0.2;
  // Session open and end log lines per second at most (bursts of 5 s worth).
  double session_log_per_s = 20;
  // Bearer tokens (--auth_tokens); empty: callers are told apart by their mTLS identity only.
  TokenTable auth_tokens;
  BatcherOptions batcher;
  // When the memory a burst of windows left free goes back to the system (heap_release.h).
  HeapReleaseOptions heap_release;
  // Scans unlike their model's sensor: flagged, refused or not checked (sensor_mismatch.h).
  SensorMismatchOptions sensor_mismatch;
  // Run the network once per batch size up to max_batch_size before serving: oneDNN builds its
  // kernels per shape, and the first call of each size is several times slower.
  bool warm_up = true;
  // Bytes of freed CPU tensor blocks the caching allocator may keep for reuse (0: no bound). The
  // warm-up's blocks of every batch size are released after it either way.
  size_t cpu_cache_bytes = size_t{1} << 30;
  // A model repository (--model_repository; empty: the one model_path, for the server's life).
  RepositoryOptions repository;
  int repository_poll_s = 0;  // how often the repository is scanned for changes (0: on SIGHUP)
};

// One model the server serves: its sensor geometry and window, its baselines and its network
// versions. Model 0 is the default, for sessions that name none.
struct ServedModel {
  std::string name;
  ModelMetadata metadata;
  RangeProjector projector;
  std::string queue_suffix;  // of its baselines' batcher queues: "" for model 0, else "@NAME"
  std::vector<std::unique_ptr<Predictor>> baselines;
  std::unique_ptr<ServedModels> versions;  // null: the baselines only
  int past_frames() const { return metadata.network.past_frames; }
  int future_frames() const { return metadata.network.future_frames(); }
};

class ServiceState {
 public:
  // `engine` may be null: then only the baselines are served. With options.repository.dir the
  // network's versions come from the repository through `loader` (engine null), and metadata is
  // the repository's (PeekRepositoryMetadata): its sensor and window are the served model's.
  static absl::StatusOr<std::unique_ptr<ServiceState>> Create(ServiceOptions options,
                                                              const Engine* engine,
                                                              ModelMetadata metadata,
                                                              ServerMetrics* metrics,
                                                              ModelLoader loader = nullptr);
  ~ServiceState();

  const ServiceOptions& options() const { return options_; }
  // The default model's (model 0's) metadata and geometry.
  const ModelMetadata& metadata() const { return served_[0]->metadata; }
  const RangeProjector& projector() const { return served_[0]->projector; }
  int model_count() const { return static_cast<int>(served_.size()); }
  const ServedModel& model(int index) const { return *served_[index]; }
  // The default version's engine (null with the baselines only).
  const Engine* engine() const;
  ServedModels* models() { return served_[0]->versions.get(); }
  // Scans the model repository and loads, swaps and retires versions (the poll thread, SIGHUP).
  absl::StatusOr<std::string> ReloadModels();
  SessionStore& sessions() { return sessions_; }
  Batcher& batcher() { return *batcher_; }
  ServerMetrics& metrics() { return *metrics_; }
  int past_frames() const { return served_[0]->past_frames(); }
  // The scan period of a model's sensor (its training data's rate): its sessions' default.
  int64_t model_period_us(int index = 0) const {
    return static_cast<int64_t>(std::llround(1e6 / served_[index]->metadata.sensor.scan_rate_hz));
  }
  int future_frames() const { return served_[0]->future_frames(); }
  std::vector<std::string> predictors() const;

  absl::StatusOr<SessionSettings> ResolveSettings(const v1::SessionOptions& options) const;
  // The caller's identity for the sensor (see AuthorizeCaller).
  absl::StatusOr<std::string> Authorize(const grpc::ServerContextBase& context,
                                        const std::string& sensor_id) const
      ABSL_LOCKS_EXCLUDED(tokens_mutex_);
  // A new token table for calls from now on (SIGHUP); sessions keep their owners.
  void ReplaceAuthTokens(TokenTable tokens) ABSL_LOCKS_EXCLUDED(tokens_mutex_);
  // A scan of a session of settings.model_index's model, into that model's range image.
  // The scan as the settings' model sees it; its mismatches with the model's sensor counted, and
  // in SensorMismatchMode::kRefuse a FAILED_PRECONDITION naming them.
  absl::StatusOr<DecodedScan> Decode(const v1::Scan& scan, const SessionSettings& settings);
  // Logs a session's first scan unlike its model's sensor (once per session: `session` says
  // whether it was the first).
  void LogSensorMismatch(SensorSession& session, const DecodedScan& scan);
  // Records what a session's Accept found and spent (its gap, registration, window).
  void RecordAccepted(const AcceptedScan& accepted);
  std::shared_ptr<SensorSession> NewSession(const std::string& sensor_id,
                                            const SessionSettings& settings) const;
  void SessionsChanged() { metrics_->SetActiveSessions(sessions_.size()); }
  // A session opened or ended (closed, expired, its stream gone): the sessions gauge and one
  // log line, rate-limited (--session_log_per_s) since clients open and close sessions at will.
  void SessionOpened(const SensorSession& session, const char* rpc);
  // `scans`: those it accepted, when known (-1: not logged).
  void SessionEnded(const std::string& sensor_id, const char* event, int64_t scans = -1);

  WriteWatchdog& write_watchdog() { return write_watchdog_; }
  // Bytes of stream answers waiting to be written, over all streams.
  void AddUnwrittenBytes(int64_t delta) { unwritten_bytes_.fetch_add(delta); }
  int64_t unwritten_bytes() const { return unwritten_bytes_.load(); }

  using PredictionCallback = std::function<void(absl::StatusOr<v1::Prediction>)>;
  // Queues a window; `done` gets the encoded prediction (or why there is none) exactly once
  // unless this returns an error or the returned item is withdrawn. With a session, the window
  // counts against its max_queued_per_sensor until answered (a withdrawer calls ReleaseWindow).
  absl::StatusOr<std::shared_ptr<WorkItem>> SubmitWindow(
      PredictorInput window, const SessionSettings& settings, ScanMeta meta,
      Clock::time_point accepted, Clock::time_point deadline, std::function<bool()> cancelled,
      PredictionCallback done, const std::shared_ptr<SensorSession>& session = nullptr);

  void FillModelInfo(v1::ModelInfo* info) const;
  // The warm-up of ServiceOptions::warm_up, of each network version before it serves; returns
  // the seconds it took.
  absl::StatusOr<double> WarmUp(const ModelVersion& version);
  // Ends PredictNext sessions idle for longer than the timeout and cancels streams whose writes
  // stalled (called every housekeeping_period_ms by the state's own thread).
  void Housekeep();
  void ExpireIdleSessions();

 private:
  ServiceState(ServiceOptions options, ServerMetrics* metrics);
  // A model's context: its projector and baselines (their queues added to the batcher).
  absl::StatusOr<std::unique_ptr<ServedModel>> NewModel(const std::string& name,
                                                        ModelMetadata metadata,
                                                        std::string queue_suffix);

  const ServiceOptions options_;
  ServerMetrics* metrics_;
  SessionStore sessions_;
  // The predictors the batcher's queues compute with: declared before it, so they outlive it.
  std::vector<std::unique_ptr<ServedModel>> served_;  // [0]: the default model
  std::unique_ptr<Batcher> batcher_;
  size_t released_cache_bytes_ = 0;  // by the warm-up
  mutable absl::Mutex tokens_mutex_;
  std::shared_ptr<const TokenTable> auth_tokens_ ABSL_GUARDED_BY(tokens_mutex_);
  WriteWatchdog write_watchdog_;
  std::atomic<int64_t> unwritten_bytes_{0};
  HeapRelease heap_release_;
  std::unique_ptr<PeriodicThread> housekeeping_;  // started by Create, stopped first
  std::unique_ptr<PeriodicThread> repository_poll_;
  LogRateLimiter session_log_;
};

// A gRPC deadline as a steady-clock time point (max when there is none).
Clock::time_point SteadyDeadline(std::chrono::system_clock::time_point deadline);

}  // namespace lidarcast::server
