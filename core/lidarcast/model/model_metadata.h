// What a model file says about its weights, without the weights: the network and sensor it was
// trained for and where it came from. Torch-free, so that tools, the client and the server's
// request handling can read it without LibTorch headers.
#pragma once

#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "lidarcast/geometry/sensor_config.h"
#include "lidarcast/model/fusion_selector.h"
#include "lidarcast/model/network_config.h"

namespace lidarcast {

inline constexpr int kModelFormatVersion = 1;

struct Provenance {
  std::string data;  // what it was trained on
  int epochs = 0;
  std::string losses;        // e.g. "range 1.0, mask 1.0, chamfer 0.0"
  std::string code_version;  // lidarcast version that wrote the file
  std::string notes;
};

struct ModelMetadata {
  NetworkConfig network;
  SensorConfig sensor;
  Provenance provenance;
  // The learned selector of a fusion model (network.prior == PriorKind::kFusion), else none.
  std::optional<FusionSelector> fusion;
};

// The metadata as stored in a model file: {"network": ..., "sensor": ..., "provenance": ...,
// and for fusion models "fusion": ...}.
std::string ModelMetadataToJson(const ModelMetadata& metadata);
// The inverse; `where` (a file name) begins every error message.
absl::StatusOr<ModelMetadata> ModelMetadataFromJson(absl::string_view text,
                                                    absl::string_view where);

// The network config must describe the sensor's range image; a fusion model needs its selector.
absl::Status CheckConsistent(const ModelMetadata& metadata);

}  // namespace lidarcast
