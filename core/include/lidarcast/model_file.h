// lidarcast model files: the weights with everything needed to use them (network config,
// sensor, provenance) in one file, and import of state dicts trained with the reference.
//
// The file is a PyTorch pickle (torch::pickle_save), so Python can open it with torch.load:
// {"format": "lidarcast-model", "format_version": 1, "metadata": <JSON text>,
//  "state_dict": {name: tensor}}.
#pragma once

#include <filesystem>
#include <map>
#include <string>

#include "absl/status/statusor.h"
#include "lidarcast/network_config.h"
#include "lidarcast/sensor_config.h"
#include "lidarcast/tcnet.h"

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
};

struct LoadedModel {
  ModelMetadata metadata;
  TCNet net{nullptr};
};

using StateDict = std::map<std::string, torch::Tensor>;

absl::Status SaveModel(const std::filesystem::path& path, const ModelMetadata& metadata,
                       TCNet& net);
absl::StatusOr<LoadedModel> LoadModel(const std::filesystem::path& path);
absl::StatusOr<ModelMetadata> ReadModelMetadata(const std::filesystem::path& path);
// The metadata as stored in a model file: {"network": ..., "sensor": ..., "provenance": ...}.
std::string ModelMetadataToJson(const ModelMetadata& metadata);

// All parameters and buffers of net.
StateDict GetStateDict(TCNet& net);
// Copies a state dict into net; every name must be present with its shape, and no others.
absl::Status SetStateDict(TCNet& net, const StateDict& dict);

// A state dict saved by PyTorch as a plain dict of tensors (torch.save(dict(model.state_dict())))
// or one nested under "state_dict" with a "model." prefix, as tools/convert_checkpoint.py writes
// from Lightning checkpoints.
absl::StatusOr<StateDict> ReadTorchStateDict(const std::filesystem::path& path);

// The network config must describe the sensor's range image.
absl::Status CheckConsistent(const ModelMetadata& metadata);

}  // namespace lidarcast
