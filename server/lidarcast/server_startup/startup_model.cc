#include "lidarcast/server_startup/startup_model.h"

#include <algorithm>

#include "absl/strings/match.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/network/model_file.h"
#include "lidarcast/predict/cuda_forward.h"
#include "lidarcast/server/model_versions.h"
#include "lidarcast/server/structured_log.h"

namespace lidarcast::server {

BatcherOptions BatcherOptionsFor(const std::string& device, int max_batch_size,
                                 int max_queue_delay_us, int max_queue_size, int engines) {
  const bool cuda = absl::StartsWith(device, "cuda");
  BatcherOptions o;
  o.max_batch_size = max_batch_size > 0 ? max_batch_size : (cuda ? 32 : 8);
  o.max_queue_delay_us = max_queue_delay_us >= 0 ? max_queue_delay_us : (cuda ? 1000 : 0);
  o.max_queue_size = std::max(1, max_queue_size);
  o.workers = engines > 0 ? engines : (cuda ? 2 : 1);
  return o;
}

EngineOptions EngineOptionsFor(const EngineFlags& flags, const ServiceOptions& options) {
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

absl::StatusOr<StartupModel> LoadStartupModel(const EngineOptions& engine_options,
                                              bool baselines_only, ServiceOptions* options) {
  StartupModel model;
  model.repository = !options->repository.dir.empty();
  if (model.repository) {
    if (baselines_only) return absl::InvalidArgumentError("--baselines_only serves no repository");
    LIDARCAST_ASSIGN_OR_RETURN(model.metadata, PeekRepositoryMetadata(options->repository));
    model.loader =
        [engine_options](const std::string& path) -> absl::StatusOr<std::unique_ptr<Engine>> {
      LIDARCAST_ASSIGN_OR_RETURN(std::unique_ptr<Engine> e, Engine::Load(path, engine_options));
      if (const std::string error = e->cuda_graph_error(); !error.empty()) {
        LogEvent(LogLevel::kWarning, "cuda_graphs_off", {{"error", error}, {"model", path}});
      }
      return e;
    };
  } else if (baselines_only) {
    LIDARCAST_ASSIGN_OR_RETURN(model.metadata, ReadModelMetadata(options->model_path));
  } else {
    LIDARCAST_ASSIGN_OR_RETURN(model.engine, Engine::Load(options->model_path, engine_options));
    if (const std::string error = model.engine->cuda_graph_error(); !error.empty()) {
      LogEvent(LogLevel::kWarning, "cuda_graphs_off", {{"error", error}});
    }
    model.metadata = model.engine->metadata();
    options->precision = model.engine->precision();
  }
  return model;
}

}  // namespace lidarcast::server
