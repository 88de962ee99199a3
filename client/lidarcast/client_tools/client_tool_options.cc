#include "lidarcast/client_tools/client_tool_options.h"

#include <filesystem>

namespace lidarcast::client {

absl::Status ValidateClientToolOptions(const ClientToolOptions& options) {
  if (options.format != "bin" && options.format != "ply") {
    return absl::InvalidArgumentError("--format is bin or ply");
  }
  return absl::OkStatus();
}

std::string SummaryJsonPath(const ClientToolOptions& options) {
  if (!options.json_out.empty() || options.out.empty()) return options.json_out;
  return (std::filesystem::path(options.out) / "client_summary.json").string();
}

}  // namespace lidarcast::client
