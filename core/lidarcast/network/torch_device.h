// A device name from a flag or a request ("cpu", "cuda", "cuda:N") checked against this LibTorch.
#pragma once

#include <torch/torch.h>

#include <string>

#include "absl/status/statusor.h"

namespace lidarcast {

// INVALID_ARGUMENT for names that are not cpu or cuda[:N]; FAILED_PRECONDITION for CUDA where
// this LibTorch has none or no GPU is visible.
absl::StatusOr<torch::Device> ParseTorchDevice(const std::string& name);

}  // namespace lidarcast
