// PLY files: binary little-endian export of point clouds, for viewers such as MeshLab or
// CloudCompare, and reading the vertices of ascii, binary_little_endian and binary_big_endian
// files (fields x, y, z and intensity by PointRecordDecoder; other elements, such as faces,
// skipped). Reading errors name the file and the line or byte where reading stopped.
#pragma once

#include <filesystem>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "lidarcast/geometry/point_cloud.h"

namespace lidarcast {

// Vertices with float x, y, z and, when the cloud has it, float intensity.
absl::Status WritePly(const std::filesystem::path& path, const PointCloud& cloud);

// bytes: a whole PLY file; name: how errors call it.
absl::StatusOr<PointCloud> ParsePly(absl::string_view bytes, absl::string_view name);
absl::StatusOr<PointCloud> ReadPly(const std::filesystem::path& path);

}  // namespace lidarcast
