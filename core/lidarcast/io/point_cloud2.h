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

// Decodes a sensor_msgs/PointCloud2 message (ROS 1's type, read from a bag or a topic) without
// including ROS here: Message is any type with the message's fields.
template <typename Message>
absl::StatusOr<PointCloud> DecodePointCloud2Message(const Message& msg) {
  PointCloud2Layout layout;
  layout.height = msg.height;
  layout.width = msg.width;
  layout.is_bigendian = msg.is_bigendian != 0;
  layout.point_step = msg.point_step;
  layout.row_step = msg.row_step;
  for (const auto& f : msg.fields) layout.fields.push_back({f.name, f.offset, f.datatype, f.count});
  return DecodePointCloud2(layout, msg.data);
}

}  // namespace lidarcast
