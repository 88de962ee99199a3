// The layout of a ROS sensor_msgs/PointCloud2 message without ROS: its fields by name, offset and
// datatype, point and row steps, byte order, and the bytes. Decoding finds x, y, z and intensity
// by name (PointRecordDecoder), in any order and point step, little or big endian.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "lidarcast/geometry/point_cloud.h"

namespace lidarcast {

struct PointCloud2Field {
  std::string name;
  uint32_t offset = 0;
  uint8_t datatype = 0;  // sensor_msgs/PointField: INT8 = 1 ... FLOAT64 = 8
  uint32_t count = 1;
};

struct PointCloud2Layout {
  uint32_t height = 0, width = 0;
  std::vector<PointCloud2Field> fields;
  bool is_bigendian = false;
  uint32_t point_step = 0, row_step = 0;
};

absl::StatusOr<PointCloud> DecodePointCloud2(const PointCloud2Layout& layout,
                                             absl::Span<const uint8_t> data);

}  // namespace lidarcast
