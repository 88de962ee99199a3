// ROS 1 bags (read with Debian's librosbag-storage): one sensor_msgs/PointCloud2 topic as a
// drive, the header stamps as timestamps, poses from nav_msgs/Odometry or /tf with /tf_static.
#pragma once

#include <filesystem>

#include "absl/status/statusor.h"
#include "lidarcast/drive/recorded_drive.h"

namespace lidarcast {

absl::StatusOr<RecordedDrive> OpenRosbagDrive(const std::filesystem::path& path,
                                              const DriveOptions& options);

}  // namespace lidarcast
