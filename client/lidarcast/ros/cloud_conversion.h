// sensor_msgs/PointCloud2 to and from lidarcast's clouds. Incoming clouds are read by field name
// in any layout (x, y, z and an optional intensity of any numeric type, any point step and
// padding, either byte order: lidarcast/io/point_cloud2.h, as the bag reader reads them);
// points that are not finite (the NaN holes of an organised cloud) or at exactly (0, 0, 0) (the
// drivers' mark of no return) are left out. Outgoing clouds are float32 x, y, z, and for the
// cloud of all steps a uint16 `step` field.
#pragma once

#include <sensor_msgs/PointCloud2.h>

#include <cstddef>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/geometry/point_cloud.h"

namespace lidarcast::ros_node {

struct DecodedCloud {
  PointCloud cloud;     // the finite points that are returns
  size_t left_out = 0;  // the others
};

// INVALID_ARGUMENT naming what is wrong: a field of an unknown datatype, no x, y or z, fields
// beyond the point step, row_step under width x point_step, data shorter than height x row_step,
// or no finite point at all.
absl::StatusOr<DecodedCloud> CloudFromPointCloud2(const sensor_msgs::PointCloud2& msg);

// One dense cloud of the points (height 1).
sensor_msgs::PointCloud2 PointCloud2FromCloud(const PointCloud& cloud,
                                              const std_msgs::Header& header);

// The points of every step, each with its step number (steps[k] is step k + 1).
sensor_msgs::PointCloud2 PointCloud2FromSteps(const std::vector<PointCloud>& steps,
                                              const std_msgs::Header& header);

}  // namespace lidarcast::ros_node
