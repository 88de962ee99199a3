#include "lidarcast/network/torch_device.h"

#include "absl/strings/str_cat.h"

namespace lidarcast {

absl::StatusOr<torch::Device> ParseTorchDevice(const std::string& name) {
  try {
    const torch::Device device(name);
    if (!device.is_cpu() && !device.is_cuda()) {
      return absl::InvalidArgumentError(absl::StrCat("device '", name, "' is not cpu or cuda[:N]"));
    }
    if (device.is_cuda() && !torch::cuda::is_available()) {
      return absl::FailedPreconditionError(
          absl::StrCat("device '", name, "': this LibTorch has no CUDA or no GPU is visible"));
    }
    const auto gpus = static_cast<int64_t>(torch::cuda::device_count());
    if (device.is_cuda() && device.has_index() && device.index() >= gpus) {
      return absl::InvalidArgumentError(
          absl::StrCat("device '", name, "': only ", gpus, " GPUs visible"));
    }
    return device;
  } catch (const c10::Error&) {
    return absl::InvalidArgumentError(absl::StrCat("device '", name, "' is not cpu or cuda[:N]"));
  }
}

}  // namespace lidarcast
