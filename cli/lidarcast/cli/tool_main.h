// Start-up shared by the command-line tools: usage text, flag parsing, error exit.
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"

namespace lidarcast::tools {

// Parses flags (--help prints the usage and all flags); returns the positional arguments.
std::vector<std::string> InitTool(int argc, char** argv, const std::string& usage);
// Prints "<tool>: <status>" to stderr and returns the process exit code for it.
int ExitWith(const absl::Status& status);

}  // namespace lidarcast::tools
