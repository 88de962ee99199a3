#include "lidarcast/ros/cloud_conversion.h"

#include <cstring>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/io/point_cloud2.h"

namespace lidarcast::ros_node {
namespace {

constexpr uint32_t kXyzBytes = 12;
constexpr uint32_t kStepOffset = 12;
constexpr uint32_t kStepPointBytes = 16;  // x y z step, padded to a multiple of 4

void AddField(const char* name, uint32_t offset, uint8_t datatype, sensor_msgs::PointCloud2* msg) {
  sensor_msgs::PointField field;
  field.name = name;
  field.offset = offset;
  field.datatype = datatype;
  field.count = 1;
  msg->fields.push_back(field);
}

void StartCloud(const std_msgs::Header& header, size_t points, uint32_t point_step,
                sensor_msgs::PointCloud2* msg) {
  msg->header = header;
  msg->height = 1;
  msg->width = static_cast<uint32_t>(points);
  msg->is_bigendian = false;
  msg->is_dense = true;
  msg->point_step = point_step;
  msg->row_step = point_step * msg->width;
  msg->data.assign(static_cast<size_t>(msg->row_step), 0);
  AddField("x", 0, sensor_msgs::PointField::FLOAT32, msg);
  AddField("y", 4, sensor_msgs::PointField::FLOAT32, msg);
  AddField("z", 8, sensor_msgs::PointField::FLOAT32, msg);
}

}  // namespace

absl::StatusOr<DecodedCloud> CloudFromPointCloud2(const sensor_msgs::PointCloud2& msg) {
  DecodedCloud out;
  LIDARCAST_ASSIGN_OR_RETURN(out.cloud, DecodePointCloud2Message(msg));
  const uint64_t points = uint64_t{msg.width} * msg.height;
  out.left_out = static_cast<size_t>(points - out.cloud.size());
  if (out.cloud.empty()) {
    return absl::InvalidArgumentError(
        points == 0 ? "the cloud has no points"
                    : absl::StrCat("none of the cloud's ", points,
                                   " points is finite and a return (not 0, 0, 0)"));
  }
  return out;
}

sensor_msgs::PointCloud2 PointCloud2FromCloud(const PointCloud& cloud,
                                              const std_msgs::Header& header) {
  sensor_msgs::PointCloud2 msg;
  StartCloud(header, cloud.size(), kXyzBytes, &msg);
  uint8_t* out = msg.data.data();
  for (const Eigen::Vector3f& p : cloud.points) {
    std::memcpy(out, p.data(), kXyzBytes);
    out += kXyzBytes;
  }
  return msg;
}

sensor_msgs::PointCloud2 PointCloud2FromSteps(const std::vector<PointCloud>& steps,
                                              const std_msgs::Header& header) {
  size_t points = 0;
  for (const PointCloud& step : steps) points += step.size();
  sensor_msgs::PointCloud2 msg;
  StartCloud(header, points, kStepPointBytes, &msg);
  AddField("step", kStepOffset, sensor_msgs::PointField::UINT16, &msg);
  uint8_t* out = msg.data.data();
  for (size_t k = 0; k < steps.size(); ++k) {
    const uint16_t step = static_cast<uint16_t>(k + 1);
    for (const Eigen::Vector3f& p : steps[k].points) {
      std::memcpy(out, p.data(), kXyzBytes);
      std::memcpy(out + kStepOffset, &step, sizeof(step));
      out += kStepPointBytes;
    }
  }
  return msg;
}

}  // namespace lidarcast::ros_node
