// The network versions a server serves: one model file for its whole life (--model), or the
// versions of one model in a model repository (--model_repository), loaded while serving.
//
// A new version loads beside the one serving, is warmed up and gets its own batcher queue (two
// versions' windows never share a batch); then new windows go to it. Windows already queued
// finish on the version they were queued for: each holds its version until answered, and a
// superseded version is unloaded (its queue removed, its engine freed) once nothing holds it.
// A version that fails to load (an unreadable file, a sensor or window size unlike the serving
// one's) is refused with its reason, and the version serving goes on; it is tried again once
// its file changes.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "lidarcast/model/model_metadata.h"
#include "lidarcast/server/batcher.h"
#include "lidarcast/server/model_repository.h"
#include "lidarcast/v1/lidarcast.pb.h"

namespace lidarcast {
class Engine;
class EnginePredictor;
}  // namespace lidarcast

namespace lidarcast::server {

// One loaded version: its engine and the batcher queue its windows go to.
struct ModelVersion {
  ModelVersion();
  ~ModelVersion();
  std::string name;
  int64_t version = 0;
  std::string path;
  std::string queue;      // the batcher queue of its windows
  std::string predictor;  // what its answers' `predictor` says
  ModelMetadata metadata;
  QueueOptions batching;
  std::unique_ptr<Engine> owned_engine;  // empty when the engine is borrowed (--model)
  const Engine* engine = nullptr;
  std::unique_ptr<EnginePredictor> network;
};

// Whether the server can serve a model: range inputs only, its sensor and network sizes equal,
// ranges within the wire format's.
absl::Status CheckServable(const ModelMetadata& metadata);

using ModelLoader = std::function<absl::StatusOr<std::unique_ptr<Engine>>(const std::string&)>;
// Runs a new version before it serves (the server's warm-up); an error refuses the version.
using ModelWarmUp = std::function<absl::Status(const ModelVersion&)>;

struct RepositoryOptions {
  std::string dir;
  std::string model;  // the model these versions are of; empty: the first by name
  VersionPolicy policy;
  int max_resident_versions = 2;  // loaded at once, the versions being unloaded included
  QueueOptions default_batching;  // the server's flags; a model's config.json overrides them
};

// The metadata of the version a repository would serve first (the newest the policy picks whose
// file reads), without loading an engine: the server's sensor and window.
absl::StatusOr<ModelMetadata> PeekRepositoryMetadata(const RepositoryOptions& options);

class ModelVersions {
 public:
  // The one model file (--model): version 1 of a model named after the file, engine borrowed,
  // its windows in the queue "model" and its answers' predictor "NAME/1".
  static absl::StatusOr<std::unique_ptr<ModelVersions>> Fixed(const std::string& path,
                                                              const Engine* engine,
                                                              QueueOptions batching,
                                                              Batcher* batcher,
                                                              const ModelWarmUp& warm_up);
  // A repository: its versions loaded now; an error when none can serve.
  static absl::StatusOr<std::unique_ptr<ModelVersions>> FromRepository(RepositoryOptions options,
                                                                       ModelLoader loader,
                                                                       Batcher* batcher,
                                                                       const ModelWarmUp& warm_up);

  // The version a window goes to: the default (version 0) or that version; NOT_FOUND when it is
  // not ready, UNAVAILABLE when no version is.
  absl::StatusOr<std::shared_ptr<const ModelVersion>> Resolve(const std::string& model,
                                                              int64_t version) const
      ABSL_LOCKS_EXCLUDED(mutex_);
  std::shared_ptr<const ModelVersion> Default() const ABSL_LOCKS_EXCLUDED(mutex_);
  bool repository() const { return !options_.dir.empty(); }
  const std::string& model_name() const { return name_; }
  const std::string& repository_dir() const { return options_.dir; }

  // Scans the repository and loads, swaps and retires versions (the poll thread, SIGHUP);
  // returns what changed, for the log. A no-op for a fixed model.
  absl::StatusOr<std::string> Reload() ABSL_LOCKS_EXCLUDED(reload_mutex_, mutex_);
  // Unloads superseded versions nothing holds any more (housekeeping).
  void UnloadIdle() ABSL_LOCKS_EXCLUDED(mutex_);
  // Versions resident now: serving, and superseded but not yet unloaded.
  int resident() const ABSL_LOCKS_EXCLUDED(mutex_);
  void FillStatus(v1::ModelInfo* info) const ABSL_LOCKS_EXCLUDED(mutex_);

 private:
  struct Status {
    std::string name;
    int64_t version = 0;
    std::string path;
    v1::ModelVersionState state = v1::MODEL_VERSION_STATE_UNSPECIFIED;
    std::string reason;
    uintmax_t size = 0;  // of the file that failed, so that only a changed file is tried again
    int64_t modified_ns = 0;
    QueueOptions batching;
  };
  ModelVersions(RepositoryOptions options, ModelLoader loader, Batcher* batcher,
                ModelWarmUp warm_up)
      : options_(std::move(options)),
        loader_(std::move(loader)),
        batcher_(batcher),
        warm_up_(std::move(warm_up)) {}
  absl::StatusOr<std::shared_ptr<ModelVersion>> Load(const RepositoryVersion& v,
                                                     QueueOptions batching);
  void SetStatus(const Status& s) ABSL_LOCKS_EXCLUDED(mutex_);

  const RepositoryOptions options_;
  const ModelLoader loader_;
  Batcher* const batcher_;
  const ModelWarmUp warm_up_;
  std::string name_;
  absl::Mutex reload_mutex_ ABSL_ACQUIRED_BEFORE(mutex_);  // one reload at a time
  mutable absl::Mutex mutex_;
  std::map<int64_t, std::shared_ptr<ModelVersion>> ready_ ABSL_GUARDED_BY(mutex_);
  std::shared_ptr<ModelVersion> default_ ABSL_GUARDED_BY(mutex_);
  std::vector<std::shared_ptr<ModelVersion>> unloading_ ABSL_GUARDED_BY(mutex_);
  std::map<int64_t, Status> statuses_ ABSL_GUARDED_BY(mutex_);
};

}  // namespace lidarcast::server
