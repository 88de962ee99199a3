#include "lidarcast/client_tools/load_options.h"

namespace lidarcast::client {

absl::StatusOr<LoadMode> ParseLoadMode(absl::string_view mode) {
  if (mode == "unary") return LoadMode::kUnary;
  if (mode == "stream") return LoadMode::kStream;
  return absl::InvalidArgumentError("--mode is stream or unary");
}

absl::Status ValidateLoadOptions(const LoadOptions& options) {
  if (!(options.rate > 0)) return absl::InvalidArgumentError("--rate must be > 0");
  return DropperFor(options.dropper_for, 0).status();
}

}  // namespace lidarcast::client
