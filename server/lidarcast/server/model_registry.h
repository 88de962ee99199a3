// The models a server serves: each with its sensor geometry and window, its baselines and its
// network's versions (model_versions.h), their warm-up, and what GetModelInfo says of them.
// Model 0 is the default, for sessions that name neither a model nor a sensor.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/model/model_metadata.h"
#include "lidarcast/predict/predictor.h"
#include "lidarcast/server/batcher.h"
#include "lidarcast/server/model_versions.h"
#include "lidarcast/server/service_options.h"
#include "lidarcast/v1/lidarcast.pb.h"

namespace lidarcast {
class Engine;
}  // namespace lidarcast

namespace lidarcast::server {

// The predictor name of a model's own network (TCNet or fusion) in SessionOptions.predictor;
// "tcnet" is taken for it too, as earlier clients name it.
inline constexpr char kNetworkPredictor[] = "model";

struct ServedModel {
  std::string name;
  ModelMetadata metadata;
  RangeProjector projector;
  std::string queue_suffix;  // of its baselines' batcher queues: "" for model 0, else "@NAME"
  std::vector<std::unique_ptr<Predictor>> baselines;
  std::unique_ptr<ModelVersions> versions;  // null: the baselines only
  int past_frames() const { return metadata.network.past_frames; }
  int future_frames() const { return metadata.network.future_frames(); }
  // Its sensor's scan period (its training data's rate): its sessions' default.
  int64_t period_us() const;
};

class ModelRegistry {
 public:
  // `engine` may be null: then only the baselines are served. With options.repository.dir the
  // network's versions come from the repository through `loader` (engine null), and metadata is
  // the repository's (PeekRepositoryMetadata): its sensor and window are the default model's.
  // The baselines' and versions' queues are added to `batcher`, which must outlive the registry
  // only until Batcher::Stop.
  static absl::StatusOr<std::unique_ptr<ModelRegistry>> Create(const ServiceOptions& options,
                                                               const Engine* engine,
                                                               ModelMetadata metadata,
                                                               const ModelLoader& loader,
                                                               Batcher* batcher);

  int size() const { return static_cast<int>(models_.size()); }
  const ServedModel& model(int index) const { return *models_[index]; }
  // The index of the model called `name`, else of the first for the sensor `sensor`, else (both
  // empty) 0; NOT_FOUND listing what is served.
  absl::StatusOr<int> Find(const std::string& name, const std::string& sensor) const;
  // Whether a model's sessions may ask for `predictor` (its network or a baseline).
  bool Serves(int index, const std::string& predictor) const;
  // What SessionOptions.predictor may name for the default model.
  std::vector<std::string> predictors() const;
  // The network version a window of `model` goes to now: its default or the pinned `version`
  // (0: the default); held by the window until it is answered.
  absl::StatusOr<std::shared_ptr<const ModelVersion>> Resolve(int index, const std::string& model,
                                                              int64_t version) const;

  // Scans the model repository and loads, swaps and retires versions; returns what changed.
  absl::StatusOr<std::string> Reload();
  // Unloads superseded versions nothing holds any more.
  void UnloadIdle();
  int resident_versions() const;
  void FillModelInfo(v1::ModelInfo* info) const;

 private:
  ModelRegistry(const ServiceOptions& options, Batcher* batcher)
      : options_(options), batcher_(batcher) {}
  // A model's context: its projector and baselines (their queues added to the batcher).
  absl::StatusOr<std::unique_ptr<ServedModel>> NewModel(const std::string& name,
                                                        ModelMetadata metadata,
                                                        std::string queue_suffix);
  // Adds the repository's models other than the default one; a model none of whose versions can
  // serve is left out (logged).
  absl::Status AddRepositoryModels(const RepositoryOptions& options, const ModelLoader& loader,
                                   const ModelWarmUp& warm_up);
  // The warm-up of ServiceOptions::warm_up, of each network version before it serves; returns
  // the seconds it took.
  absl::StatusOr<double> WarmUp(const ModelVersion& version);

  const ServiceOptions& options_;
  Batcher* const batcher_;
  std::vector<std::unique_ptr<ServedModel>> models_;  // [0]: the default model
  size_t released_cache_bytes_ = 0;                   // by the last warm-up
};

}  // namespace lidarcast::server
