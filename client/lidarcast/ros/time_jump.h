// The order of a sensor's header stamps: a stamp before the previous one is time jumping back
// (a bag played in a loop, a simulator restarted), after which the scans start a new window; a
// stamp equal to the previous one is the same scan again.
#pragma once

#include <cstdint>
#include <optional>

namespace lidarcast::ros_node {

enum class StampOrder { kFirst, kForward, kRepeated, kBackward };

const char* StampOrderName(StampOrder order);

class TimeJumpDetector {
 public:
  // Where stamp_ns falls against the previous stamp; kRepeated leaves the previous one as it was.
  StampOrder Observe(int64_t stamp_ns);
  void Reset() { last_ns_.reset(); }
  std::optional<int64_t> last_ns() const { return last_ns_; }

 private:
  std::optional<int64_t> last_ns_;
};

}  // namespace lidarcast::ros_node
