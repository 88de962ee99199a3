// What lidarcast-server serves at start: the engine's options, the batching defaults for the
// device, and the model (an engine loaded here, a repository's loader, or a model file's
// metadata alone for the baselines).
#pragma once

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "lidarcast/model/model_metadata.h"
#include "lidarcast/predict/engine.h"
#include "lidarcast/server/batcher.h"
#include "lidarcast/server/service_options.h"
#include "lidarcast/server/service_state.h"

namespace lidarcast::server {

// The batch and queue flags as given; a value below zero (engines: zero or below) takes the
// device's default. GPUs batch for throughput: a millisecond of waiting is 1% of a 10 Hz
// sensor's period and lets windows that arrive together share a graph launch; CPUs gain
// nothing from waiting.
BatcherOptions BatcherOptionsFor(const std::string& device, int max_batch_size,
                                 int max_queue_delay_us, int max_queue_size, int engines);

struct EngineFlags {
  std::string device = "cpu";
  int threads = 0;
  bool cuda_graphs = true;
};

// One CUDA stream per engine worker; every batch size up to the largest warmed at load.
EngineOptions EngineOptionsFor(const EngineFlags& flags, const ServiceOptions& options);

struct StartupModel {
  std::unique_ptr<Engine> engine;  // none for a repository or baselines_only
  ModelMetadata metadata;
  ModelLoader loader;  // a repository's
  bool repository = false;
};

// options->repository.dir set: the repository's newest metadata and a loader; baselines_only:
// options->model_path's metadata; else the engine of options->model_path (its precision into
// options->precision). INVALID_ARGUMENT for baselines_only with a repository.
absl::StatusOr<StartupModel> LoadStartupModel(const EngineOptions& engine_options,
                                              bool baselines_only, ServiceOptions* options);

}  // namespace lidarcast::server
