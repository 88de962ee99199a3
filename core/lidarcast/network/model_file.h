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
#include "lidarcast/model/model_metadata.h"
#include "lidarcast/network/tcnet.h"

namespace lidarcast {

struct LoadedModel {
  ModelMetadata metadata;
  TCNet net{nullptr};
};

using StateDict = std::map<std::string, torch::Tensor>;

absl::Status SaveModel(const std::filesystem::path& path, const ModelMetadata& metadata,
                       TCNet& net);
absl::StatusOr<LoadedModel> LoadModel(const std::filesystem::path& path);
absl::StatusOr<ModelMetadata> ReadModelMetadata(const std::filesystem::path& path);

// All parameters and buffers of net.
StateDict GetStateDict(TCNet& net);
// Copies a state dict into net; every name must be present with its shape, and no others.
absl::Status SetStateDict(TCNet& net, const StateDict& dict);

// A state dict saved by PyTorch as a plain dict of tensors (torch.save(dict(model.state_dict())))
// or one nested under "state_dict" with a "model." prefix, as tools/convert_checkpoint.py writes
// from Lightning checkpoints.
absl::StatusOr<StateDict> ReadTorchStateDict(const std::filesystem::path& path);

}  // namespace lidarcast
