// Whole-file reads and writes with errors that name the file.
#pragma once

#include <filesystem>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace lidarcast {

absl::StatusOr<std::string> ReadFileBytes(const std::filesystem::path& path);
// Writes to a temporary file beside path and renames it, so readers never see half a file.
absl::Status WriteFileBytes(const std::filesystem::path& path, absl::string_view bytes);

}  // namespace lidarcast
