// Binary little-endian PLY export of point clouds, for viewers such as MeshLab or CloudCompare.
#pragma once

#include <filesystem>

#include "absl/status/status.h"
#include "lidarcast/geometry/point_cloud.h"

namespace lidarcast {

// Vertices with float x, y, z and, when the cloud has it, float intensity.
absl::Status WritePly(const std::filesystem::path& path, const PointCloud& cloud);

}  // namespace lidarcast
