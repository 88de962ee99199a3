#include "lidarcast/ros/stamps.h"

namespace lidarcast::ros_node {

int64_t StampNanoseconds(const ros::Time& stamp) {
  return static_cast<int64_t>(stamp.sec) * 1'000'000'000 + static_cast<int64_t>(stamp.nsec);
}

int64_t StampMicroseconds(const ros::Time& stamp) { return StampNanoseconds(stamp) / 1000; }

ros::Time StepStamp(const ros::Time& scan_stamp, int64_t period_us, int step) {
  ros::Time t;
  t.fromNSec(static_cast<uint64_t>(StampNanoseconds(scan_stamp) +
                                   static_cast<int64_t>(step) * period_us * 1000));
  return t;
}

}  // namespace lidarcast::ros_node
