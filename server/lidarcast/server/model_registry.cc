#include "lidarcast/server/model_registry.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/io/wire_format.h"
#include "lidarcast/network/caching_cpu_allocator.h"
#include "lidarcast/predict/baselines.h"
#include "lidarcast/predict/engine.h"
#include "lidarcast/predict/engine_predictor.h"
#include "lidarcast/server/caller_identity.h"
#include "lidarcast/server/clock.h"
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

// The repository model a server serves by default: the one named, else the first by name.
absl::StatusOr<std::string> DefaultRepositoryModel(const RepositoryOptions& options) {
  if (!options.model.empty()) return options.model;
  LIDARCAST_ASSIGN_OR_RETURN(const std::vector<RepositoryModel> scanned,
                             ScanModelRepository(options.dir, options.policy));
  if (scanned.empty()) {
    return absl::NotFoundError(
        absl::StrCat("the model repository ", options.dir, " holds no model"));
  }
  return scanned.front().name;
}

}  // namespace

int64_t ServedModel::period_us() const {
  return static_cast<int64_t>(std::llround(1e6 / metadata.sensor.scan_rate_hz));
}

absl::StatusOr<std::unique_ptr<ModelRegistry>> ModelRegistry::Create(const ServiceOptions& options,
                                                                     const Engine* engine,
                                                                     ModelMetadata metadata,
                                                                     const ModelLoader& loader,
                                                                     Batcher* batcher) {
  const bool repository = !options.repository.dir.empty();
  if (repository && (engine != nullptr || !loader)) {
    return absl::InvalidArgumentError("a model repository takes a loader and no engine");
  }
  std::unique_ptr<ModelRegistry> registry(new ModelRegistry(options, batcher));
  ModelRegistry* raw = registry.get();
  ModelWarmUp warm;
  if (options.warm_up) {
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
  const QueueOptions batching{options.batcher.max_batch_size, options.batcher.max_queue_delay_us};
  std::string default_name = std::filesystem::path(options.model_path).stem().string();
  if (repository) {
    LIDARCAST_ASSIGN_OR_RETURN(default_name, DefaultRepositoryModel(options.repository));
  }
  LIDARCAST_ASSIGN_OR_RETURN(std::unique_ptr<ServedModel> first,
                             registry->NewModel(default_name, std::move(metadata), ""));
  registry->models_.push_back(std::move(first));
  ServedModel& model = *registry->models_[0];
  if (repository) {
    RepositoryOptions ro = options.repository;
    ro.default_batching = batching;
    ro.model = default_name;
    LIDARCAST_ASSIGN_OR_RETURN(model.versions,
                               ModelVersions::FromRepository(ro, loader, batcher, warm));
    if (!(model.versions->Default()->metadata.sensor == model.metadata.sensor)) {
      return absl::FailedPreconditionError(
          "the repository's serving version has another sensor than its metadata said");
    }
    LIDARCAST_RETURN_IF_ERROR(registry->AddRepositoryModels(ro, loader, warm));
  } else if (engine != nullptr) {
    LIDARCAST_ASSIGN_OR_RETURN(
        model.versions, ModelVersions::Fixed(options.model_path, engine, batching, batcher, warm));
  }
  return registry;
}

absl::Status ModelRegistry::AddRepositoryModels(const RepositoryOptions& options,
                                                const ModelLoader& loader,
                                                const ModelWarmUp& warm_up) {
  LIDARCAST_ASSIGN_OR_RETURN(const std::vector<RepositoryModel> scanned,
                             ScanModelRepository(options.dir, options.policy));
  for (const RepositoryModel& m : scanned) {
    if (m.name == models_[0]->name) continue;
    RepositoryOptions other = options;
    other.model = m.name;
    absl::Status added = [&]() -> absl::Status {
      LIDARCAST_ASSIGN_OR_RETURN(ModelMetadata peeked, PeekRepositoryMetadata(other));
      LIDARCAST_ASSIGN_OR_RETURN(std::unique_ptr<ServedModel> model,
                                 NewModel(m.name, std::move(peeked), "@" + m.name));
      LIDARCAST_ASSIGN_OR_RETURN(model->versions,
                                 ModelVersions::FromRepository(other, loader, batcher_, warm_up));
      models_.push_back(std::move(model));
      return absl::OkStatus();
    }();
    if (!added.ok()) {
      LogEvent(LogLevel::kError, "model_not_served",
               {{"model", m.name}, {"error", added.ToString()}});
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<ServedModel>> ModelRegistry::NewModel(const std::string& name,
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

absl::StatusOr<int> ModelRegistry::Find(const std::string& name, const std::string& sensor) const {
  if (name.empty() && sensor.empty()) return 0;
  for (size_t i = 0; i < models_.size(); ++i) {
    if (name.empty() ? models_[i]->metadata.sensor.name == sensor : models_[i]->name == name) {
      return static_cast<int>(i);
    }
  }
  std::vector<std::string> have;
  for (const auto& m : models_) {
    have.push_back(absl::StrCat(m->name, " (", m->metadata.sensor.name, ")"));
  }
  return absl::NotFoundError(absl::StrCat(name.empty() ? "no model for the sensor '" : "no model '",
                                          BoundedEcho(name.empty() ? sensor : name),
                                          "'; this server serves ", absl::StrJoin(have, ", ")));
}

bool ModelRegistry::Serves(int index, const std::string& predictor) const {
  const ServedModel& model = *models_[index];
  if (predictor == kNetworkPredictor) return model.versions != nullptr;
  return batcher_->Serves(predictor + model.queue_suffix);
}

std::vector<std::string> ModelRegistry::predictors() const {
  std::vector<std::string> names;
  const ModelVersions* versions = models_[0]->versions.get();
  if (versions != nullptr && versions->Default() != nullptr) names.emplace_back(kNetworkPredictor);
  for (const char* n : {"constant_velocity", "ray_tracing", "identity"}) {
    if (batcher_->Serves(n)) names.emplace_back(n);
  }
  return names;
}

absl::StatusOr<std::shared_ptr<const ModelVersion>> ModelRegistry::Resolve(int index,
                                                                           const std::string& model,
                                                                           int64_t version) const {
  const ModelVersions* versions = models_[index]->versions.get();
  if (versions == nullptr) return absl::UnavailableError("this server serves no network");
  return versions->Resolve(model, version);
}

absl::StatusOr<std::string> ModelRegistry::Reload() {
  std::vector<std::string> changes;
  for (const auto& model : models_) {
    if (model->versions == nullptr) continue;
    LIDARCAST_ASSIGN_OR_RETURN(std::string changed, model->versions->Reload());
    if (!changed.empty()) {
      changes.push_back(models_.size() > 1 ? absl::StrCat(model->name, ": ", changed) : changed);
    }
  }
  const std::string changed = absl::StrJoin(changes, "; ");
  if (!changed.empty()) {
    LogEvent(LogLevel::kInfo, "model_repository_changed", {{"changes", changed}});
  }
  return changed;
}

void ModelRegistry::UnloadIdle() {
  for (const auto& model : models_) {
    if (model->versions != nullptr) model->versions->UnloadIdle();
  }
}

int ModelRegistry::resident_versions() const {
  int resident = 0;
  for (const auto& model : models_) {
    if (model->versions != nullptr) resident += model->versions->resident();
  }
  return resident;
}

absl::StatusOr<double> ModelRegistry::WarmUp(const ModelVersion& version) {
  const Clock::time_point start = Clock::now();
  const EnginePredictor& network = *version.network;
  const SensorConfig& sensor = version.metadata.sensor;
  const int past = version.metadata.network.past_frames;
  const int max_batch = options_.batcher.max_batch_size;
  PredictorInput window;
  window.past_ranges.assign(past, std::vector<float>(sensor.height * sensor.width, 10.0f));
  // With poses a model's prior needs no scan registration, which a featureless window defeats.
  window.past_poses.assign(past, Pose::Identity());
  std::vector<const PredictorInput*> batch;
  if (version.engine->constant_prior_outputs() != nullptr) {
    // The network is skipped (a fusion model): nothing is built per batch size. A batch of
    // concurrent windows brings in the memory that the first sensors' windows need at once
    // (a fresh page costs more than the window's arithmetic on it).
    batch.assign(std::min(max_batch, 4), &window);
    LIDARCAST_ASSIGN_OR_RETURN(std::vector<PredictorOutput> out, network.PredictBatch(batch));
    return std::chrono::duration<double>(Clock::now() - start).count();
  }
  for (int b = 1; b <= max_batch; ++b) {
    batch.push_back(&window);
    LIDARCAST_ASSIGN_OR_RETURN(std::vector<PredictorOutput> out, network.PredictBatch(batch));
  }
  // Each batch size left its own blocks in the caching allocator (2 GB for the shipped model up
  // to batch 8). The kernels oneDNN built stay; the memory goes, except that of batches of two
  // and one, which runs of them put back so that the first predictions of one or two sensors are
  // as fast as later ones (larger batches fault their memory in once, when load brings them).
  released_cache_bytes_ = ReleaseCachingCpuAllocatorCache();
  for (int b = std::min(2, max_batch); b >= 1; --b) {
    batch.assign(b, &window);
    LIDARCAST_ASSIGN_OR_RETURN(std::vector<PredictorOutput> out, network.PredictBatch(batch));
  }
  return std::chrono::duration<double>(Clock::now() - start).count();
}

void ModelRegistry::FillModelInfo(v1::ModelInfo* info) const {
  const ServedModel& model = *models_[0];
  info->set_model_path(options_.model_path);
  FillSensorGeometry(model.metadata.sensor, info->mutable_sensor());
  info->set_past_frames(model.past_frames());
  info->set_future_frames(model.future_frames());
  for (const std::string& p : predictors()) info->add_predictors(p);
  for (auto e : {v1::SCAN_ENCODING_POINTS_XYZ_F32, v1::SCAN_ENCODING_POINTS_XYZI_F32,
                 v1::SCAN_ENCODING_RANGE_IMAGE_U16, v1::SCAN_ENCODING_RANGE_IMAGE_F32}) {
    info->add_scan_encodings(e);
  }
  info->add_prediction_encodings(v1::PREDICTION_ENCODING_POINTS_F32);
  info->add_prediction_encodings(v1::PREDICTION_ENCODING_RANGE_IMAGE_U16);
  info->set_range_scale_m(kWireRangeScaleM);
  const ModelVersions* versions = model.versions.get();
  const std::shared_ptr<const ModelVersion> serving = versions ? versions->Default() : nullptr;
  const ModelMetadata& m = serving ? serving->metadata : model.metadata;
  info->set_parameters(m.network.ParameterCount());
  info->set_gmac_per_window(static_cast<double>(m.network.Macs()) * 1e-9);
  info->set_device(serving ? serving->engine->device() : "none");
  if (serving != nullptr) {
    info->set_device_name(serving->engine->device_name());
    info->set_device_memory_bytes(serving->engine->device_memory_bytes());
    info->set_network_path(serving->engine->network_path());
    if (versions->repository()) info->set_model_path(serving->path);
  }
  // Every model's versions, each with its model's sensor and window.
  for (const auto& served : models_) {
    if (served->versions == nullptr) continue;
    const int first = info->versions_size();
    served->versions->FillStatus(info);
    for (int i = first; i < info->versions_size(); ++i) {
      v1::ModelVersionStatus* v = info->mutable_versions(i);
      FillSensorGeometry(served->metadata.sensor, v->mutable_sensor());
      v->set_past_frames(served->past_frames());
      v->set_future_frames(served->future_frames());
    }
  }
  info->set_model_repository(options_.repository.dir);
  info->set_engines(options_.batcher.workers);
  info->set_max_batch_size(options_.batcher.max_batch_size);
  info->set_precision(serving ? serving->engine->precision() : options_.precision);
  info->set_max_points_per_scan(static_cast<uint32_t>(options_.max_points_per_scan));
  info->set_mask_threshold(m.network.mask_threshold);
  info->set_metadata_json(ModelMetadataToJson(m));
  info->set_period_us(model.period_us());
}

}  // namespace lidarcast::server
