// The fusion model file lidarcast-train-fusion writes: the selector with its sensor and
// provenance, and a TCNet refinement stage whose output layer is zero, so that the model's answer
// is exactly the selector's choice (fused_predictor.h).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "lidarcast/fusion_fit/drive_specs.h"
#include "lidarcast/fusion_fit/train_fusion_options.h"
#include "lidarcast/geometry/sensor_config.h"
#include "lidarcast/model/fusion_selector.h"
#include "lidarcast/model/model_metadata.h"
#include "lidarcast/model/network_config.h"

namespace lidarcast {

// The refinement stage: a small TCNet over the sensor's range image (PriorKind::kFusion).
NetworkConfig FusionRefinerConfig(const SensorConfig& sensor);

// `settings`: those served (with the constant-velocity fallback where it applies); `rows`: the
// selector's training pixels.
ModelMetadata FusionModelMetadata(const TrainFusionOptions& options,
                                  const std::vector<DriveSpec>& specs, const SensorConfig& sensor,
                                  const TrainingSettings& settings, const FusionSelector& selector,
                                  int64_t rows);

// The TCNet stage is initialised from `seed` before its output layer is zeroed: the same
// metadata and seed give the same file.
absl::Status WriteFusionModel(const ModelMetadata& metadata, int seed, const std::string& path);

}  // namespace lidarcast
