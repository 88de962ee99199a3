// Point Cloud Library's PCD files (format 0.7 and the older 0.6 header): DATA ascii, binary and
// binary_compressed (LZF, fields stored one after another). Points come from the fields x, y, z
// and intensity (PointRecordDecoder); any other field (ring, time, padding "_") is skipped.
// Errors name the file and the line or byte where reading stopped.
#pragma once

#include <filesystem>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "lidarcast/geometry/point_cloud.h"

namespace lidarcast {

// bytes: a whole PCD file; name: how errors call it.
absl::StatusOr<PointCloud> ParsePcd(absl::string_view bytes, absl::string_view name);
absl::StatusOr<PointCloud> ReadPcd(const std::filesystem::path& path);

}  // namespace lidarcast
