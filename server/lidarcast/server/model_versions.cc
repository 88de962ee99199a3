#include "lidarcast/server/model_versions.h"

#include <algorithm>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/io/wire_format.h"
#include "lidarcast/network/model_file.h"
#include "lidarcast/predict/engine.h"
#include "lidarcast/predict/engine_predictor.h"
#include "lidarcast/server/caller_identity.h"
#include "lidarcast/server/structured_log.h"

namespace lidarcast::server {

ModelVersion::ModelVersion() = default;
ModelVersion::~ModelVersion() = default;

absl::Status CheckServable(const ModelMetadata& m) {
  if (m.network.input_xyz || m.network.input_intensity) {
    return absl::FailedPreconditionError(
        "the server serves range-only models; this one also takes xyz or intensity inputs");
  }
  if (m.sensor.height != m.network.height || m.sensor.width != m.network.width) {
    return absl::FailedPreconditionError("the model's sensor and network sizes differ");
  }
  if (m.sensor.max_range_m > kWireMaxRangeM) {
    return absl::FailedPreconditionError(
        absl::StrCat("the model's sensor reaches ", m.sensor.max_range_m,
                     " m; the wire format's uint16 ranges end at ", kWireMaxRangeM,
                     " m, so farther returns would vanish from sessions and answers"));
  }
  return absl::OkStatus();
}

namespace {

// A new version must fit the sessions the serving one holds: the same sensor and window.
absl::Status CheckLike(const ModelMetadata& serving, const ModelMetadata& next) {
  if (!(serving.sensor == next.sensor)) {
    return absl::FailedPreconditionError(absl::StrCat(
        "its sensor (", next.sensor.name, " ", next.sensor.height, " x ", next.sensor.width,
        ") is not the serving version's (", serving.sensor.name, " ", serving.sensor.height, " x ",
        serving.sensor.width, "); a session's scans would not fit it"));
  }
  if (serving.network.past_frames != next.network.past_frames ||
      serving.network.future_frames() != next.network.future_frames()) {
    return absl::FailedPreconditionError(
        absl::StrCat("its window (", next.network.past_frames, " past, ",
                     next.network.future_frames(), " future frames) is not the serving version's (",
                     serving.network.past_frames, ", ", serving.network.future_frames(), ")"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<ModelMetadata> PeekRepositoryMetadata(const RepositoryOptions& options) {
  LIDARCAST_ASSIGN_OR_RETURN(const std::vector<RepositoryModel> scanned,
                             ScanModelRepository(options.dir, options.policy));
  std::vector<std::string> why;
  for (const RepositoryModel& m : scanned) {
    // The default model: the one named, or the first by name.
    if (options.model.empty() ? &m != &scanned.front() : m.name != options.model) continue;
    for (auto v = m.versions.rbegin(); v != m.versions.rend(); ++v) {
      absl::StatusOr<ModelMetadata> metadata = ReadModelMetadata(v->file);
      if (metadata.ok()) return metadata;
      why.push_back(std::string(metadata.status().message()));
    }
  }
  return absl::NotFoundError(absl::StrCat(
      "no readable model version in ", options.dir,
      options.model.empty() ? std::string() : absl::StrCat(" for model '", options.model, "'"),
      why.empty() ? std::string() : absl::StrCat(": ", absl::StrJoin(why, "; "))));
}

absl::StatusOr<std::unique_ptr<ModelVersions>> ModelVersions::Fixed(const std::string& path,
                                                                    const Engine* engine,
                                                                    QueueOptions batching,
                                                                    Batcher* batcher,
                                                                    const ModelWarmUp& warm_up) {
  std::unique_ptr<ModelVersions> models(new ModelVersions({}, nullptr, batcher, warm_up));
  auto v = std::make_shared<ModelVersion>();
  v->name = std::filesystem::path(path).stem().string();
  v->version = 1;
  v->path = path;
  v->queue = "model";
  // Named after what made the answer, as a repository's versions are: NAME/1.
  v->predictor = absl::StrCat(v->name.empty() ? "model" : v->name, "/1");
  v->metadata = engine->metadata();
  v->batching = batching;
  v->engine = engine;
  v->network = std::make_unique<EnginePredictor>(engine);
  if (warm_up) LIDARCAST_RETURN_IF_ERROR(warm_up(*v));
  LIDARCAST_RETURN_IF_ERROR(
      batcher->AddQueue(v->queue, NetworkBatches(v->network.get()), batching));
  models->name_ = v->name;
  absl::MutexLock lock(&models->mutex_);
  models->statuses_[1] = {v->name, 1, path, v1::MODEL_VERSION_READY, "", 0, 0, batching};
  models->ready_[1] = v;
  models->default_ = std::move(v);
  return models;
}

absl::StatusOr<std::unique_ptr<ModelVersions>> ModelVersions::FromRepository(
    RepositoryOptions options, ModelLoader loader, Batcher* batcher, const ModelWarmUp& warm_up) {
  if (options.max_resident_versions < 2) {
    return absl::InvalidArgumentError(
        "--max_resident_versions must be at least 2: a new version loads beside the serving one");
  }
  LIDARCAST_ASSIGN_OR_RETURN(const std::vector<RepositoryModel> scanned,
                             ScanModelRepository(options.dir, options.policy));
  std::string name = options.model;
  if (name.empty()) {
    if (scanned.empty()) {
      return absl::NotFoundError(
          absl::StrCat("the model repository ", options.dir, " holds no model"));
    }
    name = scanned.front().name;  // the first by name
  }
  std::unique_ptr<ModelVersions> models(
      new ModelVersions(std::move(options), std::move(loader), batcher, warm_up));
  models->name_ = name;
  LIDARCAST_ASSIGN_OR_RETURN(const std::string changes, models->Reload());
  if (models->Default() == nullptr) {
    v1::ModelInfo info;
    models->FillStatus(&info);
    std::vector<std::string> why;
    for (const v1::ModelVersionStatus& s : info.versions()) {
      why.push_back(absl::StrCat("version ", s.version(), ": ", s.reason()));
    }
    return absl::FailedPreconditionError(absl::StrCat(
        "no version of model '", name, "' in ", models->options_.dir, " can serve",
        why.empty() ? std::string(" (none there)") : absl::StrCat(": ", absl::StrJoin(why, "; "))));
  }
  return models;
}

absl::StatusOr<std::shared_ptr<ModelVersion>> ModelVersions::Load(const RepositoryVersion& rv,
                                                                  QueueOptions batching) {
  LIDARCAST_ASSIGN_OR_RETURN(std::unique_ptr<Engine> engine, loader_(rv.file.string()));
  LIDARCAST_RETURN_IF_ERROR(CheckServable(engine->metadata()));
  if (std::shared_ptr<const ModelVersion> serving = Default()) {
    LIDARCAST_RETURN_IF_ERROR(CheckLike(serving->metadata, engine->metadata()));
  }
  auto v = std::make_shared<ModelVersion>();
  v->name = rv.name;
  v->version = rv.version;
  v->path = rv.file.string();
  v->queue = absl::StrCat("model@", rv.name, "/", rv.version);
  v->predictor = absl::StrCat(rv.name, "/", rv.version);
  v->metadata = engine->metadata();
  v->batching = batching;
  v->engine = engine.get();
  v->owned_engine = std::move(engine);
  v->network = std::make_unique<EnginePredictor>(v->engine);
  if (warm_up_) LIDARCAST_RETURN_IF_ERROR(warm_up_(*v));
  LIDARCAST_RETURN_IF_ERROR(
      batcher_->AddQueue(v->queue, NetworkBatches(v->network.get()), batching));
  return v;
}

void ModelVersions::SetStatus(const Status& s) {
  absl::MutexLock lock(&mutex_);
  statuses_[s.version] = s;
}

absl::StatusOr<std::string> ModelVersions::Reload() {
  if (!repository()) return std::string();
  absl::MutexLock reload(&reload_mutex_);
  LIDARCAST_ASSIGN_OR_RETURN(const std::vector<RepositoryModel> scanned,
                             ScanModelRepository(options_.dir, options_.policy));
  const RepositoryModel* model = nullptr;
  for (const RepositoryModel& m : scanned) {
    if (m.name == name_) model = &m;
  }
  std::vector<std::string> changes;
  std::vector<int64_t> wanted;
  if (model != nullptr) {
    QueueOptions batching = options_.default_batching;
    if (model->batching.max_batch_size) batching.max_batch_size = *model->batching.max_batch_size;
    if (model->batching.max_queue_delay_us) {
      batching.max_queue_delay_us = *model->batching.max_queue_delay_us;
    }
    for (const RepositoryVersion& rv : model->versions) {
      wanted.push_back(rv.version);
      Status status{name_, rv.version, rv.file.string(), v1::MODEL_VERSION_LOADING,
                    "",    rv.size,    rv.modified_ns,   batching};
      {
        absl::MutexLock lock(&mutex_);
        if (ready_.count(rv.version) > 0) continue;
        // Wanted again while still finishing its windows (a roll-back): it serves again as it is.
        const auto back = std::find_if(unloading_.begin(), unloading_.end(),
                                       [&](const auto& v) { return v->version == rv.version; });
        if (back != unloading_.end()) {
          ready_[rv.version] = std::move(*back);
          unloading_.erase(back);
          statuses_[rv.version].state = v1::MODEL_VERSION_READY;
          statuses_[rv.version].reason.clear();
          changes.push_back(absl::StrCat("version ", rv.version, " kept"));
          continue;
        }
        const auto seen = statuses_.find(rv.version);
        if (seen != statuses_.end() && seen->second.state == v1::MODEL_VERSION_FAILED &&
            seen->second.size == rv.size && seen->second.modified_ns == rv.modified_ns) {
          continue;  // refused before; tried again once the file changes
        }
        const int resident = static_cast<int>(ready_.size() + unloading_.size());
        if (resident >= options_.max_resident_versions) {
          status.reason =
              absl::StrCat("waiting: ", resident, " versions resident (--max_resident_versions ",
                           options_.max_resident_versions, ")");
          statuses_[rv.version] = status;
          continue;
        }
        statuses_[rv.version] = status;
      }
      LogEvent(LogLevel::kInfo, "model_version_loading",
               {{"model", name_}, {"version", absl::StrCat(rv.version)}, {"file", status.path}});
      absl::StatusOr<std::shared_ptr<ModelVersion>> loaded =
          model->config_error.empty() ? Load(rv, batching)
                                      : absl::StatusOr<std::shared_ptr<ModelVersion>>(
                                            absl::InvalidArgumentError(model->config_error));
      if (!loaded.ok()) {
        status.state = v1::MODEL_VERSION_FAILED;
        status.reason = std::string(loaded.status().message());
        SetStatus(status);
        LogEvent(LogLevel::kError, "model_version_refused",
                 {{"model", name_},
                  {"version", absl::StrCat(rv.version)},
                  {"error", loaded.status().ToString()}});
        changes.push_back(absl::StrCat("version ", rv.version, " refused"));
        continue;
      }
      status.state = v1::MODEL_VERSION_READY;
      absl::MutexLock lock(&mutex_);
      statuses_[rv.version] = status;
      ready_[rv.version] = *std::move(loaded);
      changes.push_back(absl::StrCat("version ", rv.version, " loaded"));
    }
  }
  // The newest wanted version that is ready serves; without one, the one serving stays.
  absl::MutexLock lock(&mutex_);
  std::shared_ptr<ModelVersion> next;
  for (const auto& [version, v] : ready_) {
    if (std::count(wanted.begin(), wanted.end(), version) > 0) next = v;
  }
  if (next == nullptr) next = default_;
  if (next != default_) {
    LogEvent(LogLevel::kInfo, "model_version_serving",
             {{"model", name_},
              {"version", absl::StrCat(next->version)},
              {"previous", default_ ? absl::StrCat(default_->version) : "none"}});
    changes.push_back(absl::StrCat("version ", next->version, " serving"));
    default_ = next;
  }
  for (auto it = ready_.begin(); it != ready_.end();) {
    if (it->second == default_ || std::count(wanted.begin(), wanted.end(), it->first) > 0) {
      ++it;
      continue;
    }
    statuses_[it->first].state = v1::MODEL_VERSION_UNLOADING;
    statuses_[it->first].reason = "superseded; finishing its queued windows";
    unloading_.push_back(it->second);
    changes.push_back(absl::StrCat("version ", it->first, " unloading"));
    it = ready_.erase(it);
  }
  return absl::StrJoin(changes, ", ");
}

void ModelVersions::UnloadIdle() {
  std::vector<std::shared_ptr<ModelVersion>> freed;  // destroyed after the lock
  {
    absl::MutexLock lock(&mutex_);
    for (auto it = unloading_.begin(); it != unloading_.end();) {
      // Only this list holds it: no window is queued for it, computing or being answered.
      if (it->use_count() == 1 && batcher_->RemoveQueue((*it)->queue).ok()) {
        LogEvent(LogLevel::kInfo, "model_version_unloaded",
                 {{"model", (*it)->name}, {"version", absl::StrCat((*it)->version)}});
        statuses_.erase((*it)->version);
        freed.push_back(std::move(*it));
        it = unloading_.erase(it);
      } else {
        ++it;
      }
    }
  }
}

absl::StatusOr<std::shared_ptr<const ModelVersion>> ModelVersions::Resolve(const std::string& model,
                                                                           int64_t version) const {
  absl::MutexLock lock(&mutex_);
  if (!model.empty() && model != name_) {
    return absl::NotFoundError(
        absl::StrCat("no model '", BoundedEcho(model), "'; this server serves '", name_, "'"));
  }
  if (version == 0) {
    if (default_ == nullptr) return absl::UnavailableError("no model version is ready");
    return std::shared_ptr<const ModelVersion>(default_);
  }
  const auto it = ready_.find(version);
  if (it == ready_.end()) {
    std::vector<std::string> have;
    for (const auto& [v, _] : ready_) have.push_back(absl::StrCat(v));
    return absl::NotFoundError(absl::StrCat("model '", name_, "' has no ready version ", version,
                                            " (ready: ", absl::StrJoin(have, ", "), ")"));
  }
  return std::shared_ptr<const ModelVersion>(it->second);
}

std::shared_ptr<const ModelVersion> ModelVersions::Default() const {
  absl::MutexLock lock(&mutex_);
  return default_;
}

int ModelVersions::resident() const {
  absl::MutexLock lock(&mutex_);
  return static_cast<int>(ready_.size() + unloading_.size());
}

void ModelVersions::FillStatus(v1::ModelInfo* info) const {
  absl::MutexLock lock(&mutex_);
  for (const auto& [version, s] : statuses_) {
    v1::ModelVersionStatus* out = info->add_versions();
    out->set_name(s.name);
    out->set_version(version);
    out->set_state(s.state);
    out->set_reason(s.reason);
    out->set_path(s.path);
    out->set_is_default(default_ != nullptr && default_->version == version);
    out->set_max_batch_size(s.batching.max_batch_size);
    out->set_max_queue_delay_us(s.batching.max_queue_delay_us);
  }
}

}  // namespace lidarcast::server
