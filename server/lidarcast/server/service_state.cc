#include "lidarcast/server/service_state.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/io/wire_format.h"
#include "lidarcast/network/caching_cpu_allocator.h"
#include "lidarcast/predict/baselines.h"
#include "lidarcast/predict/engine.h"
#include "lidarcast/predict/engine_predictor.h"
#include "lidarcast/server/structured_log.h"

namespace lidarcast::server {
namespace {

void FillSensorGeometry(const SensorConfig& s, v1::SensorGeometry* g) {
  g->set_name(s.name);
  g->set_height(s.height);
  g->set_width(s.width);
  g->set_fov_up_deg(s.fov_up_deg);
  g->set_fov_down_deg(s.fov_down_deg);
  g->set_min_range_m(s.min_range_m);
  g->set_max_range_m(s.max_range_m);
}

}  // namespace

Clock::time_point SteadyDeadline(std::chrono::system_clock::time_point deadline) {
  const auto now = std::chrono::system_clock::now();
  if (deadline >= now + std::chrono::hours(24 * 365)) return Clock::time_point::max();
  return Clock::now() + std::chrono::duration_cast<Clock::duration>(deadline - now);
}

absl::StatusOr<std::unique_ptr<ServiceState>> ServiceState::Create(ServiceOptions options,
                                                                   const Engine* engine,
                                                                   ModelMetadata metadata,
                                                                   ServerMetrics* metrics,
                                                                   ModelLoader loader) {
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
  const bool repository = !options.repository.dir.empty();
  if (repository && (engine != nullptr || !loader)) {
    return absl::InvalidArgumentError("a model repository takes a loader and no engine");
  }
  const bool warm_up = options.warm_up;
  if (options.cpu_cache_bytes > 0) SetCachingCpuAllocatorLimit(options.cpu_cache_bytes);
  std::unique_ptr<ServiceState> state(new ServiceState(std::move(options), metrics));
  ServiceState* raw = state.get();
  ModelWarmUp warm;
  if (warm_up) {
    warm = [raw](const ModelVersion& v) -> absl::Status {
      LIDARCAST_ASSIGN_OR_RETURN(const double seconds, raw->WarmUp(v));
      LogEvent(LogLevel::kInfo, "warmed_up",
               {{"model", v.name},
                {"version", absl::StrCat(v.version)},
                {"seconds", absl::StrCat(seconds)},
                {"released_cache_mb", absl::StrCat(raw->released_cache_bytes_ >> 20)}});
      return absl::OkStatus();
    };
  }
  const QueueOptions batching{state->options_.batcher.max_batch_size,
                              state->options_.batcher.max_queue_delay_us};
  std::string default_name = std::filesystem::path(state->options_.model_path).stem().string();
  if (repository) {
    default_name = state->options_.repository.model;
    if (default_name.empty()) {  // the first by name
      LIDARCAST_ASSIGN_OR_RETURN(
          const std::vector<RepositoryModel> scanned,
          ScanModelRepository(state->options_.repository.dir, state->options_.repository.policy));
      if (scanned.empty()) {
        return absl::NotFoundError(absl::StrCat("the model repository ",
                                                state->options_.repository.dir, " holds no model"));
      }
      default_name = scanned.front().name;
    }
  }
  LIDARCAST_ASSIGN_OR_RETURN(std::unique_ptr<ServedModel> first,
                             state->NewModel(default_name, std::move(metadata), ""));
  state->served_.push_back(std::move(first));
  if (repository) {
    RepositoryOptions ro = state->options_.repository;
    ro.default_batching = batching;
    ro.model = default_name;
    LIDARCAST_ASSIGN_OR_RETURN(
        state->served_[0]->versions,
        ServedModels::FromRepository(ro, loader, state->batcher_.get(), warm));
    if (!(state->served_[0]->versions->Default()->metadata.sensor ==
          state->served_[0]->metadata.sensor)) {
      return absl::FailedPreconditionError(
          "the repository's serving version has another sensor than its metadata said");
    }
    // The repository's other models, each with its own sensor, baselines and versions; one none
    // of whose versions can serve is left out (logged), the default model must serve.
    LIDARCAST_ASSIGN_OR_RETURN(const std::vector<RepositoryModel> scanned,
                               ScanModelRepository(ro.dir, ro.policy));
    for (const RepositoryModel& m : scanned) {
      if (m.name == state->served_[0]->name) continue;
      RepositoryOptions other = ro;
      other.model = m.name;
      absl::Status added = [&]() -> absl::Status {
        LIDARCAST_ASSIGN_OR_RETURN(ModelMetadata peeked, PeekRepositoryMetadata(other));
        LIDARCAST_ASSIGN_OR_RETURN(std::unique_ptr<ServedModel> model,
                                   state->NewModel(m.name, std::move(peeked), "@" + m.name));
        LIDARCAST_ASSIGN_OR_RETURN(
            model->versions,
            ServedModels::FromRepository(other, loader, state->batcher_.get(), warm));
        state->served_.push_back(std::move(model));
        return absl::OkStatus();
      }();
      if (!added.ok()) {
        LogEvent(LogLevel::kError, "model_not_served",
                 {{"model", m.name}, {"error", added.ToString()}});
      }
    }
  } else if (engine != nullptr) {
    LIDARCAST_ASSIGN_OR_RETURN(state->served_[0]->versions,
                               ServedModels::Fixed(state->options_.model_path, engine, batching,
                                                   state->batcher_.get(), warm));
  }
  state->housekeeping_ = std::make_unique<PeriodicThread>(
      std::chrono::milliseconds(state->options_.housekeeping_period_ms),
      [raw] { raw->Housekeep(); });
  if (repository && state->options_.repository_poll_s > 0) {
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

absl::StatusOr<std::unique_ptr<ServedModel>> ServiceState::NewModel(const std::string& name,
                                                                    ModelMetadata metadata,
                                                                    std::string queue_suffix) {
  LIDARCAST_RETURN_IF_ERROR(CheckServable(metadata));
  LIDARCAST_ASSIGN_OR_RETURN(RangeProjector projector, RangeProjector::Create(metadata.sensor));
  auto model = std::unique_ptr<ServedModel>(new ServedModel{
      name, std::move(metadata), std::move(projector), std::move(queue_suffix), {}, {}});
  for (BaselineKind kind :
       {BaselineKind::kIdentity, BaselineKind::kConstantVelocity, BaselineKind::kRayTracing}) {
    auto p = std::make_unique<BaselinePredictor>(kind, model->projector, model->future_frames());
    LIDARCAST_RETURN_IF_ERROR(
        batcher_->AddQueue(p->name() + model->queue_suffix, OneWindowAtATime(p.get()), {}));
    model->baselines.push_back(std::move(p));
  }
  return model;
}

absl::StatusOr<std::string> ServiceState::ReloadModels() {
  std::vector<std::string> changes;
  int resident = 0;
  for (const auto& model : served_) {
    if (model->versions == nullptr) continue;
    LIDARCAST_ASSIGN_OR_RETURN(std::string changed, model->versions->Reload());
    if (!changed.empty()) {
      changes.push_back(served_.size() > 1 ? absl::StrCat(model->name, ": ", changed) : changed);
    }
    resident += model->versions->resident();
  }
  const std::string changed = absl::StrJoin(changes, "; ");
  if (!changed.empty()) {
    LogEvent(LogLevel::kInfo, "model_repository_changed", {{"changes", changed}});
  }
  metrics_->SetResidentModelVersions(resident);
  heap_release_.Tick();
  return changed;
}

const Engine* ServiceState::engine() const {
  if (served_[0]->versions == nullptr) return nullptr;
  const std::shared_ptr<const ModelVersion> v = served_[0]->versions->Default();
  return v ? v->engine : nullptr;
}

absl::StatusOr<double> ServiceState::WarmUp(const ModelVersion& version) {
  const Clock::time_point start = Clock::now();
  const EnginePredictor& network = *version.network;
  const SensorConfig& sensor = version.metadata.sensor;
  const int past = version.metadata.network.past_frames;
  PredictorInput window;
  window.past_ranges.assign(past, std::vector<float>(sensor.height * sensor.width, 10.0f));
  // With poses a model's prior needs no scan registration, which a featureless window defeats.
  window.past_poses.assign(past, Pose::Identity());
  std::vector<const PredictorInput*> batch;
  if (version.engine->constant_prior_outputs() != nullptr) {
    // The network is skipped (a fusion model): nothing is built per batch size. A batch of
    // concurrent windows brings in the memory that the first sensors' windows need at once
    // (a fresh page costs more than the window's arithmetic on it).
    batch.assign(std::min(options_.batcher.max_batch_size, 4), &window);
    LIDARCAST_ASSIGN_OR_RETURN(std::vector<PredictorOutput> out, network.PredictBatch(batch));
    return std::chrono::duration<double>(Clock::now() - start).count();
  }
  for (int b = 1; b <= options_.batcher.max_batch_size; ++b) {
    batch.push_back(&window);
    LIDARCAST_ASSIGN_OR_RETURN(std::vector<PredictorOutput> out, network.PredictBatch(batch));
  }
  // Each batch size left its own blocks in the caching allocator (2 GB for the shipped model up
  // to batch 8). The kernels oneDNN built stay; the memory goes, except that of batches of two
  // and one, which runs of them put back so that the first predictions of one or two sensors are
  // as fast as later ones (larger batches fault their memory in once, when load brings them).
  released_cache_bytes_ = ReleaseCachingCpuAllocatorCache();
  for (int b = std::min(2, options_.batcher.max_batch_size); b >= 1; --b) {
    batch.assign(b, &window);
    LIDARCAST_ASSIGN_OR_RETURN(std::vector<PredictorOutput> out, network.PredictBatch(batch));
  }
  return std::chrono::duration<double>(Clock::now() - start).count();
}

ServiceState::ServiceState(ServiceOptions options, ServerMetrics* metrics)
    : options_(std::move(options)),
      metrics_(metrics),
      sessions_(options_.max_sessions),
      auth_tokens_(std::make_shared<const TokenTable>(options_.auth_tokens)),
      heap_release_(options_.heap_release),
      session_log_(options_.session_log_per_s, 5 * options_.session_log_per_s) {
  batcher_ = std::make_unique<Batcher>(options_.batcher, metrics_);
}

absl::StatusOr<std::string> ServiceState::Authorize(const grpc::ServerContextBase& context,
                                                    const std::string& sensor_id) const {
  std::shared_ptr<const TokenTable> tokens;
  {
    absl::MutexLock lock(&tokens_mutex_);
    tokens = auth_tokens_;
  }
  return AuthorizeCaller(context, *tokens, sensor_id);
}

void ServiceState::ReplaceAuthTokens(TokenTable tokens) {
  auto table = std::make_shared<const TokenTable>(std::move(tokens));
  absl::MutexLock lock(&tokens_mutex_);
  auth_tokens_ = std::move(table);
}

ServiceState::~ServiceState() {
  repository_poll_.reset();
  housekeeping_.reset();
  batcher_->Stop();
}

std::vector<std::string> ServiceState::predictors() const {
  std::vector<std::string> names;
  const ServedModels* versions = served_[0]->versions.get();
  if (versions != nullptr && versions->Default() != nullptr) names.emplace_back("tcnet");
  for (const char* n : {"constant_velocity", "ray_tracing", "identity"}) {
    if (batcher_->Serves(n)) names.emplace_back(n);
  }
  return names;
}

absl::StatusOr<SessionSettings> ServiceState::ResolveSettings(
    const v1::SessionOptions& options) const {
  SessionSettings s;
  // The session's model: named, or the one for the named sensor, or the default.
  if (!options.model().empty() || !options.sensor().empty()) {
    s.model_index = -1;
    for (size_t i = 0; i < served_.size() && s.model_index < 0; ++i) {
      if (options.model().empty() ? served_[i]->metadata.sensor.name == options.sensor()
                                  : served_[i]->name == options.model()) {
        s.model_index = static_cast<int>(i);
      }
    }
    if (s.model_index < 0) {
      std::vector<std::string> have;
      for (const auto& m : served_) {
        have.push_back(absl::StrCat(m->name, " (", m->metadata.sensor.name, ")"));
      }
      return absl::NotFoundError(
          absl::StrCat(options.model().empty() ? "no model for the sensor '" : "no model '",
                       BoundedEcho(options.model().empty() ? options.sensor() : options.model()),
                       "'; this server serves ", absl::StrJoin(have, ", ")));
    }
  }
  const ServedModel& model = *served_[s.model_index];
  s.predictor = PredictorName(options.predictor());
  const bool network = s.predictor == "tcnet" && model.versions != nullptr;
  if (!network && (s.predictor == "tcnet" || !batcher_->Serves(s.predictor + model.queue_suffix))) {
    return absl::InvalidArgumentError(
        absl::StrCat("unknown predictor '", BoundedEcho(options.predictor()), "'; this server has ",
                     absl::StrJoin(predictors(), ", ")));
  }
  if (options.model_version() < 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "model_version must be 0 (the default) or a version, not ", options.model_version()));
  }
  if (network) {
    s.model = options.model();
    s.model_version = options.model_version();
    LIDARCAST_RETURN_IF_ERROR(model.versions->Resolve(s.model, s.model_version).status());
  } else if (options.model_version() != 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "model_version names a network's version; the predictor '", s.predictor, "' has none"));
  }
  LIDARCAST_ASSIGN_OR_RETURN(v1::PredictionEncoding encoding,
                             ResolveEncoding(options.prediction_encoding()));
  s.prediction_encoding = encoding;
  s.latest_wins = options.latest_wins();
  s.max_sequence_jump = options_.max_sequence_jump;
  s.gap_tolerance = options_.gap_tolerance;
  switch (options.gap_policy()) {
    case v1::GAP_POLICY_REWARM:
      s.gap_policy = GapPolicy::kRewarm;
      break;
    case v1::GAP_POLICY_FILL:
      s.gap_policy = GapPolicy::kFill;
      break;
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("unknown gap policy ", static_cast<int>(options.gap_policy())));
  }
  if (options.period_us() == 0) {
    s.period_us = model_period_us(s.model_index);
  } else if (options.period_us() < 1000 || options.period_us() > 10000000) {
    return absl::InvalidArgumentError(absl::StrCat(
        "period_us must be 0 (the model's) or 1,000 to 10,000,000, not ", options.period_us()));
  } else {
    s.period_us = options.period_us();
  }
  return s;
}

absl::StatusOr<DecodedScan> ServiceState::Decode(const v1::Scan& scan,
                                                 const SessionSettings& settings) {
  const auto start = Clock::now();
  absl::StatusOr<DecodedScan> decoded =
      DecodeScan(scan, served_[settings.model_index]->projector, options_.max_points_per_scan,
                 options_.sensor_mismatch.mode != SensorMismatchMode::kOff);
  metrics_->RecordStage("decode", std::chrono::duration<double>(Clock::now() - start).count());
  if (!decoded.ok()) return decoded;
  if (decoded->points > 0) metrics_->RecordPointsPerScan(decoded->points);
  const ServedModel& model = *served_[settings.model_index];
  decoded->mismatches =
      FindSensorMismatches(decoded->fit, model.projector.config(), options_.sensor_mismatch);
  for (const SensorMismatch& m : decoded->mismatches) {
    metrics_->RecordSensorMismatch(model.name, m.reason);
  }
  if (!decoded->mismatches.empty() &&
      options_.sensor_mismatch.mode == SensorMismatchMode::kRefuse) {
    return absl::FailedPreconditionError(
        DescribeSensorMismatches(decoded->mismatches, model.name, model.projector.config()));
  }
  return decoded;
}

void ServiceState::LogSensorMismatch(SensorSession& session, const DecodedScan& scan) {
  if (scan.mismatches.empty() || !session.FirstSensorMismatch()) return;
  const ServedModel& model = *served_[session.settings().model_index];
  LogEvent(
      LogLevel::kWarning, "sensor_mismatch",
      {{"sensor_id", session.sensor_id()},
       {"model", model.name},
       {"what", DescribeSensorMismatches(scan.mismatches, model.name, model.projector.config())}});
}

void ServiceState::RecordAccepted(const AcceptedScan& accepted) {
  if (!accepted.gap.empty()) metrics_->RecordGap(accepted.window_restarted, accepted.missing_scans);
  if (accepted.registration_seconds > 0) {
    metrics_->RecordStage("registration", accepted.registration_seconds);
  }
  if (accepted.scans_needed == 0) metrics_->RecordStage("window", accepted.window_seconds);
}

std::shared_ptr<SensorSession> ServiceState::NewSession(const std::string& sensor_id,
                                                        const SessionSettings& settings) const {
  const ServedModel& model = *served_[settings.model_index];
  return std::make_shared<SensorSession>(
      sensor_id, model.past_frames(), model.projector.height() * model.projector.width(), settings,
      options_.session_odometry ? &model.projector : nullptr);
}

absl::StatusOr<std::shared_ptr<WorkItem>> ServiceState::SubmitWindow(
    PredictorInput window, const SessionSettings& settings, ScanMeta meta,
    Clock::time_point accepted, Clock::time_point deadline, std::function<bool()> cancelled,
    PredictionCallback done, const std::shared_ptr<SensorSession>& session) {
  if (session != nullptr && !session->TryReserveWindow(options_.max_queued_per_sensor)) {
    metrics_->RecordDropped("sensor_share");
    return absl::ResourceExhaustedError(
        absl::StrCat("sensor '", meta.sensor_id, "' already has ", options_.max_queued_per_sensor,
                     " windows waiting or computing, its share of the queue; retry later"));
  }
  // A network window goes to the version it resolves to now and holds it until answered.
  std::shared_ptr<const ModelVersion> version;
  if (settings.predictor == "tcnet") {
    const ServedModels* versions = served_[settings.model_index]->versions.get();
    absl::StatusOr<std::shared_ptr<const ModelVersion>> resolved =
        versions == nullptr ? absl::UnavailableError("this server serves no network")
                            : versions->Resolve(settings.model, settings.model_version);
    if (!resolved.ok()) {
      if (session != nullptr) session->ReleaseWindow();
      return resolved.status();
    }
    version = *std::move(resolved);
  }
  auto item = std::make_shared<WorkItem>();
  const ServedModel& model = *served_[settings.model_index];
  item->predictor = version ? version->queue : settings.predictor + model.queue_suffix;
  item->sensor_id = meta.sensor_id;
  item->input = std::move(window);
  item->submitted = Clock::now();
  item->deadline = deadline;
  item->cancelled = std::move(cancelled);
  const auto encoding = static_cast<v1::PredictionEncoding>(settings.prediction_encoding);
  meta.period_us = settings.period_us;
  const bool remember = session != nullptr && settings.gap_policy == GapPolicy::kFill;
  const double mask_threshold =
      version ? version->metadata.network.mask_threshold : model.metadata.network.mask_threshold;
  const RangeProjector* projector = &model.projector;
  item->done = [this, meta = std::move(meta), predictor = settings.predictor, encoding, accepted,
                done = std::move(done), session, remember, version, mask_threshold,
                projector](absl::StatusOr<WorkResult> result) {
    if (session != nullptr) session->ReleaseWindow();
    if (!result.ok()) {
      done(result.status());
      return;
    }
    if (remember) {
      std::vector<std::vector<uint16_t>> frames;
      for (size_t f = 0; f < result->output.ranges.size(); ++f) {
        frames.push_back(
            QuantizeRanges(result->output.ranges[f], result->output.mask_prob[f], mask_threshold));
      }
      session->RememberPrediction(meta.sequence, std::move(frames));
    }
    const PredictionStages& stages = result->output.stages;
    if (stages.candidates_seconds > 0) {
      metrics_->RecordStage("candidates", stages.candidates_seconds);
      metrics_->RecordStage("choice", stages.choice_seconds);
    }
    const auto encoding_start = Clock::now();
    v1::Prediction prediction;
    EncodePrediction(result->output, meta, version ? version->predictor : predictor, encoding,
                     *projector, mask_threshold, &prediction);
    metrics_->RecordStage("encode",
                          std::chrono::duration<double>(Clock::now() - encoding_start).count());
    if (version) {
      prediction.set_model(version->name);
      prediction.set_model_version(version->version);
      metrics_->RecordModelPrediction(version->name, version->version);
    }
    v1::Timings* t = prediction.mutable_timings();
    t->set_queue_seconds(result->queue_seconds);
    t->set_inference_seconds(result->inference_seconds);
    t->set_batch_size(result->batch_size);
    t->set_total_seconds(std::chrono::duration<double>(Clock::now() - accepted).count());
    done(std::move(prediction));
  };
  if (absl::Status s = batcher_->Submit(item); !s.ok()) {
    if (session != nullptr) session->ReleaseWindow();
    return s;
  }
  heap_release_.ScanAccepted();
  return item;
}

void ServiceState::FillModelInfo(v1::ModelInfo* info) const {
  info->set_model_path(options_.model_path);
  FillSensorGeometry(metadata().sensor, info->mutable_sensor());
  info->set_past_frames(past_frames());
  info->set_future_frames(future_frames());
  for (const std::string& p : predictors()) info->add_predictors(p);
  for (auto e : {v1::SCAN_ENCODING_POINTS_XYZ_F32, v1::SCAN_ENCODING_POINTS_XYZI_F32,
                 v1::SCAN_ENCODING_RANGE_IMAGE_U16, v1::SCAN_ENCODING_RANGE_IMAGE_F32}) {
    info->add_scan_encodings(e);
  }
  info->add_prediction_encodings(v1::PREDICTION_ENCODING_POINTS_F32);
  info->add_prediction_encodings(v1::PREDICTION_ENCODING_RANGE_IMAGE_U16);
  info->set_range_scale_m(kWireRangeScaleM);
  const ServedModels* models = served_[0]->versions.get();
  const std::shared_ptr<const ModelVersion> serving = models ? models->Default() : nullptr;
  const ModelMetadata& m = serving ? serving->metadata : metadata();
  info->set_parameters(m.network.ParameterCount());
  info->set_gmac_per_window(static_cast<double>(m.network.Macs()) * 1e-9);
  info->set_device(serving ? serving->engine->device() : "none");
  if (serving != nullptr) {
    info->set_device_name(serving->engine->device_name());
    info->set_device_memory_bytes(serving->engine->device_memory_bytes());
    info->set_network_path(serving->engine->network_path());
    if (models->repository()) info->set_model_path(serving->path);
  }
  // Every model's versions, each with its model's sensor and window.
  for (const auto& model : served_) {
    if (model->versions == nullptr) continue;
    const int first = info->versions_size();
    model->versions->FillStatus(info);
    for (int i = first; i < info->versions_size(); ++i) {
      v1::ModelVersionStatus* v = info->mutable_versions(i);
      FillSensorGeometry(model->metadata.sensor, v->mutable_sensor());
      v->set_past_frames(model->past_frames());
      v->set_future_frames(model->future_frames());
    }
  }
  info->set_model_repository(options_.repository.dir);
  info->set_engines(options_.batcher.workers);
  info->set_max_batch_size(options_.batcher.max_batch_size);
  info->set_precision(serving ? serving->engine->precision() : options_.precision);
  info->set_max_points_per_scan(static_cast<uint32_t>(options_.max_points_per_scan));
  info->set_mask_threshold(m.network.mask_threshold);
  info->set_metadata_json(ModelMetadataToJson(m));
  info->set_period_us(model_period_us());
}

void ServiceState::Housekeep() {
  ExpireIdleSessions();
  int resident = 0;
  for (const auto& model : served_) {
    if (model->versions == nullptr) continue;
    model->versions->UnloadIdle();
    resident += model->versions->resident();
  }
  metrics_->SetResidentModelVersions(resident);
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

void ServiceState::ExpireIdleSessions() {
  const auto expired = sessions_.ExpireIdle(std::chrono::seconds(options_.session_idle_timeout_s));
  for (const std::string& id : expired) SessionEnded(id, "session_expired");
}

void ServiceState::SessionOpened(const SensorSession& session, const char* rpc) {
  SessionsChanged();
  int64_t suppressed = 0;
  if (!session_log_.Allow(&suppressed)) return;
  LogEvent(LogLevel::kInfo, "session_opened",
           {{"sensor_id", session.sensor_id()},
            {"predictor", session.settings().predictor},
            {"rpc", rpc},
            {"session_lines_suppressed", std::to_string(suppressed)}});
}

void ServiceState::SessionEnded(const std::string& sensor_id, const char* event, int64_t scans) {
  SessionsChanged();
  int64_t suppressed = 0;
  if (!session_log_.Allow(&suppressed)) return;
  LogEvent(LogLevel::kInfo, event,
           {{"sensor_id", sensor_id},
            {"scans", scans < 0 ? std::string("unknown") : std::to_string(scans)},
            {"session_lines_suppressed", std::to_string(suppressed)}});
}

}  // namespace lidarcast::server
