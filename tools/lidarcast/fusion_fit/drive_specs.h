// What lidarcast-train-fusion's --drives and --hidden say: the named drives it learns from and the
// hidden layer widths of its selector.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace lidarcast {

struct DriveSpec {
  std::string name;
  std::filesystem::path dir;  // a recorded drive (OpenRecordedDrive)
};

// Comma-separated NAME=DRIVE items: at least two, no name twice.
absl::StatusOr<std::vector<DriveSpec>> ParseDrives(const std::string& spec);

// Comma-separated widths in [1, 1024], at most six.
absl::StatusOr<std::vector<int>> ParseHidden(const std::string& spec);

}  // namespace lidarcast
