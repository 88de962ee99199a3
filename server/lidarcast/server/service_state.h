// The server's parts and who owns them: the models (model_registry.h), the authoriser, the
// sessions, the batcher, the one way for a scan (scan_pipeline.h), and the threads that keep
// them: housekeeping (idle sessions, stalled writes, unloaded versions, memory) and the model
// repository's poll. The RPCs (prediction_service.h, stream_session.h) reach them through it.
#pragma once

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "lidarcast/model/model_metadata.h"
#include "lidarcast/server/authoriser.h"
#include "lidarcast/server/batcher.h"
#include "lidarcast/server/heap_release.h"
#include "lidarcast/server/model_registry.h"
#include "lidarcast/server/periodic_thread.h"
#include "lidarcast/server/scan_pipeline.h"
#include "lidarcast/server/server_metrics.h"
#include "lidarcast/server/service_options.h"
#include "lidarcast/server/session_log.h"
#include "lidarcast/server/session_store.h"
#include "lidarcast/server/write_watchdog.h"

namespace lidarcast {
// The engine stays out of this header, so that the request handling compiles without LibTorch.
class Engine;
}  // namespace lidarcast

namespace lidarcast::server {

class ServiceState {
 public:
  // `engine` may be null: then only the baselines are served. With options.repository.dir the
  // network's versions come from the repository through `loader` (engine null), and metadata is
  // the repository's (PeekRepositoryMetadata): its sensor and window are the default model's.
  static absl::StatusOr<std::unique_ptr<ServiceState>> Create(ServiceOptions options,
                                                              const Engine* engine,
                                                              ModelMetadata metadata,
                                                              ServerMetrics* metrics,
                                                              ModelLoader loader = nullptr);
  ~ServiceState();

  const ServiceOptions& options() const { return options_; }
  const ModelRegistry& models() const { return *models_; }
  Authoriser& authoriser() { return authoriser_; }
  SessionStore& sessions() { return sessions_; }
  SessionLog& session_log() { return session_log_; }
  ScanPipeline& pipeline() { return *pipeline_; }
  Batcher& batcher() { return *batcher_; }
  ServerMetrics& metrics() { return *metrics_; }
  WriteWatchdog& write_watchdog() { return write_watchdog_; }

  // Scans the model repository and loads, swaps and retires versions (the poll thread, SIGHUP).
  absl::StatusOr<std::string> ReloadModels();
  // Ends PredictNext sessions idle for longer than the timeout, cancels streams whose writes
  // stalled and unloads superseded versions (every housekeeping_period_ms, on its own thread).
  void Housekeep();

 private:
  ServiceState(ServiceOptions options, ServerMetrics* metrics);

  const ServiceOptions options_;
  ServerMetrics* const metrics_;
  SessionStore sessions_;
  SessionLog session_log_;
  Authoriser authoriser_;
  // The predictors the batcher's queues compute with: declared before it, so they outlive it.
  std::unique_ptr<ModelRegistry> models_;
  std::unique_ptr<Batcher> batcher_;
  HeapRelease heap_release_;
  std::unique_ptr<ScanPipeline> pipeline_;
  WriteWatchdog write_watchdog_;
  std::unique_ptr<PeriodicThread> housekeeping_;  // started by Create, stopped first
  std::unique_ptr<PeriodicThread> repository_poll_;
};

}  // namespace lidarcast::server
