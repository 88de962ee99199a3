// ROS stamps of scans and their predicted steps: lidarcast's wire carries microseconds, ROS
// nanoseconds; a step's stamp is computed from the scan's own ROS stamp so that no rounding to
// microseconds shows in it.
#pragma once

#include <ros/time.h>

#include <cstdint>

namespace lidarcast::ros_node {

int64_t StampNanoseconds(const ros::Time& stamp);
// Microseconds since the epoch of the stamp (truncated), as Scan.timestamp_us.
int64_t StampMicroseconds(const ros::Time& stamp);
// The time of predicted step `step` (1..F): the scan's stamp plus step periods.
ros::Time StepStamp(const ros::Time& scan_stamp, int64_t period_us, int step);

}  // namespace lidarcast::ros_node
