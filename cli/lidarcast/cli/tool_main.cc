#include "lidarcast/cli/tool_main.h"

#include <cstdio>

#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/flags/usage_config.h"
#include "absl/strings/match.h"

namespace lidarcast::tools {

std::vector<std::string> InitTool(int argc, char** argv, const std::string& usage) {
  absl::FlagsUsageConfig config;
  // --help lists the flags of lidarcast, not Abseil's own.
  config.contains_help_flags = [](absl::string_view file) {
    return absl::StrContains(file, "tools/") || absl::StrContains(file, "lidarcast");
  };
  config.contains_helpshort_flags = config.contains_help_flags;
  absl::SetFlagsUsageConfig(config);
  absl::SetProgramUsageMessage(usage);
  std::vector<char*> rest = absl::ParseCommandLine(argc, argv);
  return {rest.begin() + 1, rest.end()};
}

int ExitWith(const absl::Status& status) {
  if (status.ok()) return 0;
  std::fprintf(stderr, "error: %s\n", status.ToString().c_str());
  return status.code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
}

}  // namespace lidarcast::tools
