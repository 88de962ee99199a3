#include "lidarcast/cli/json_output.h"

#include <fstream>

#include "absl/strings/str_cat.h"

namespace lidarcast::tools {

absl::Status WriteJsonFile(const std::filesystem::path& path, const nlohmann::json& value) {
  std::error_code ignored;  // a folder that cannot be made shows as the write failing
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ignored);
  std::ofstream out(path);
  out << value.dump(2) << "\n";
  if (!out) return absl::PermissionDeniedError(absl::StrCat(path.string(), ": cannot write"));
  return absl::OkStatus();
}

}  // namespace lidarcast::tools
