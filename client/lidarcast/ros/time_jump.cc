#include "lidarcast/ros/time_jump.h"

namespace lidarcast::ros_node {

const char* StampOrderName(StampOrder order) {
  switch (order) {
    case StampOrder::kFirst:
      return "first";
    case StampOrder::kForward:
      return "forward";
    case StampOrder::kRepeated:
      return "repeated";
    case StampOrder::kBackward:
      return "backward";
  }
  return "?";
}

StampOrder TimeJumpDetector::Observe(int64_t stamp_ns) {
  if (!last_ns_.has_value()) {
    last_ns_ = stamp_ns;
    return StampOrder::kFirst;
  }
  if (stamp_ns == *last_ns_) return StampOrder::kRepeated;
  const StampOrder order = stamp_ns > *last_ns_ ? StampOrder::kForward : StampOrder::kBackward;
  last_ns_ = stamp_ns;
  return order;
}

}  // namespace lidarcast::ros_node
