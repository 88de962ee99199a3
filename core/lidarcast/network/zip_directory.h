// A zip archive's central directory read and checked against the archive itself, before
// LibTorch's reader allocates what it declares.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace lidarcast::internal {

struct ZipRecord {
  std::string name;
  uint64_t data_offset = 0;  // of the record's bytes (stored, not compressed) in the archive
  uint64_t size = 0;         // uncompressed
  bool stored = true;        // compression method 0
};

// The records of `zip` when it ends in a readable central directory whose every record lies
// within the archive and declares an uncompressed size no larger than the archive (LibTorch
// stores its records uncompressed). Otherwise DATA_LOSS saying what is wrong.
absl::StatusOr<std::vector<ZipRecord>> ReadZipDirectory(absl::string_view zip);

}  // namespace lidarcast::internal
