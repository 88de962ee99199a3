// Writes a tool's machine-readable summary.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>

#include "absl/status/status.h"

namespace lidarcast::tools {

absl::Status WriteJsonFile(const std::filesystem::path& path, const nlohmann::json& value);

}  // namespace lidarcast::tools
