#include "lidarcast/server/service_state.h"

#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/network/caching_cpu_allocator.h"
#include "lidarcast/server/structured_log.h"

namespace lidarcast::server {
namespace {

absl::Status CheckOptions(const ServiceOptions& options) {
  if (options.max_unanswered_per_stream < 1 || options.max_queued_per_sensor < 1 ||
      options.max_unwritten_bytes_per_stream < 1 || options.max_unwritten_bytes < 1 ||
      options.write_stall_timeout_ms < 0 || options.housekeeping_period_ms < 1 ||
      options.max_sessions < 1 || options.session_idle_timeout_s < 1 ||
      !(options.gap_tolerance > 0.0 && options.gap_tolerance < 0.5) ||
      !(options.session_log_per_s > 0.0) || options.repository_poll_s < 0) {
    return absl::InvalidArgumentError(
        "max_unanswered_per_stream, max_queued_per_sensor, the unwritten-byte budgets, "
        "housekeeping_period_ms, max_sessions, session_idle_timeout_s and session_log_per_s "
        "must be positive, write_stall_timeout_ms and repository_poll_s at least 0, "
        "gap_tolerance between 0 and 0.5");
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<std::unique_ptr<ServiceState>> ServiceState::Create(ServiceOptions options,
                                                                   const Engine* engine,
                                                                   ModelMetadata metadata,
                                                                   ServerMetrics* metrics,
                                                                   ModelLoader loader) {
  LIDARCAST_RETURN_IF_ERROR(CheckOptions(options));
  if (options.cpu_cache_bytes > 0) SetCachingCpuAllocatorLimit(options.cpu_cache_bytes);
  std::unique_ptr<ServiceState> state(new ServiceState(std::move(options), metrics));
  LIDARCAST_ASSIGN_OR_RETURN(
      state->models_, ModelRegistry::Create(state->options_, engine, std::move(metadata), loader,
                                            state->batcher_.get()));
  state->pipeline_ = std::make_unique<ScanPipeline>(
      state->options_, state->models_.get(), &state->authoriser_, &state->sessions_,
      &state->session_log_, state->batcher_.get(), &state->heap_release_, metrics);
  ServiceState* raw = state.get();
  state->housekeeping_ = std::make_unique<PeriodicThread>(
      std::chrono::milliseconds(state->options_.housekeeping_period_ms),
      [raw] { raw->Housekeep(); });
  if (!state->options_.repository.dir.empty() && state->options_.repository_poll_s > 0) {
    state->repository_poll_ = std::make_unique<PeriodicThread>(
        std::chrono::seconds(state->options_.repository_poll_s),
        [raw] {
          absl::StatusOr<std::string> changed = raw->ReloadModels();
          if (!changed.ok()) {
            LogEvent(LogLevel::kError, "model_repository_unreadable",
                     {{"error", changed.status().ToString()}});
          }
        },
        PeriodicThread::Priority::kBackground);  // a new version's load and warm-up
  }
  return state;
}

ServiceState::ServiceState(ServiceOptions options, ServerMetrics* metrics)
    : options_(std::move(options)),
      metrics_(metrics),
      sessions_(options_.max_sessions),
      session_log_(options_.session_log_per_s, &sessions_, metrics),
      authoriser_(options_.auth_tokens),
      batcher_(std::make_unique<Batcher>(options_.batcher, metrics)),
      heap_release_(options_.heap_release) {}

ServiceState::~ServiceState() {
  repository_poll_.reset();
  housekeeping_.reset();
  batcher_->Stop();
}

absl::StatusOr<std::string> ServiceState::ReloadModels() {
  LIDARCAST_ASSIGN_OR_RETURN(std::string changed, models_->Reload());
  metrics_->SetResidentModelVersions(models_->resident_versions());
  heap_release_.Tick();
  return changed;
}

void ServiceState::Housekeep() {
  const auto expired = sessions_.ExpireIdle(std::chrono::seconds(options_.session_idle_timeout_s));
  for (const std::string& id : expired) session_log_.Ended(id, "session_expired");
  models_->UnloadIdle();
  metrics_->SetResidentModelVersions(models_->resident_versions());
  heap_release_.Tick();
  if (options_.write_stall_timeout_ms > 0) {
    const int cancelled = write_watchdog_.CancelStalled(
        Clock::now(), std::chrono::milliseconds(options_.write_stall_timeout_ms));
    for (int i = 0; i < cancelled; ++i) metrics_->RecordDropped("write_stalled");
    if (cancelled > 0) {
      LogEvent(LogLevel::kWarning, "streams_cancelled",
               {{"reason", "write_stalled"}, {"streams", std::to_string(cancelled)}});
    }
  }
}

}  // namespace lidarcast::server
