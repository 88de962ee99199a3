#include "lidarcast/io/ply.h"

#include <cstring>
#include <string>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/file_util.h"

namespace lidarcast {

absl::Status WritePly(const std::filesystem::path& path, const PointCloud& cloud) {
  const bool intensity = cloud.has_intensity();
  std::string bytes =
      absl::StrCat("ply\nformat binary_little_endian 1.0\ncomment lidarcast\n", "element vertex ",
                   cloud.size(), "\nproperty float x\nproperty float y\nproperty float z\n",
                   intensity ? "property float intensity\n" : "", "end_header\n");
  const size_t stride = intensity ? 4 : 3;
  const size_t offset = bytes.size();
  bytes.resize(offset + cloud.size() * stride * sizeof(float));
  char* out = bytes.data() + offset;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const float record[4] = {cloud.points[i].x(), cloud.points[i].y(), cloud.points[i].z(),
                             intensity ? cloud.intensity[i] : 0.0f};
    std::memcpy(out + i * stride * sizeof(float), record, stride * sizeof(float));
  }
  return WriteFileBytes(path, bytes);
}

}  // namespace lidarcast
