// Transforms between named frames over time, as ROS's /tf and /tf_static and nav_msgs/Odometry
// give them: each frame has one parent; a transform is the child's pose in its parent's frame.
// A lookup composes the chain between two frames, each moving link interpolated at the time
// asked (linear in translation, spherical in rotation).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/geometry/pose.h"

namespace lidarcast {

class TransformBuffer {
 public:
  // A moving link may be looked up at most this far before its first or after its last sample.
  static constexpr int64_t kDefaultToleranceUs = 100'000;
  explicit TransformBuffer(int64_t tolerance_us = kDefaultToleranceUs)
      : tolerance_us_(tolerance_us) {}

  // A frame that changes parent is refused (TF allows one parent per frame).
  absl::Status Add(const std::string& parent, const std::string& child, int64_t stamp_us,
                   const Pose& child_in_parent, bool is_static);
  // The pose of frame in fixed's coordinates at stamp_us.
  absl::StatusOr<Pose> Lookup(const std::string& fixed, const std::string& frame,
                              int64_t stamp_us) const;
  // The frame at the top of frame's chain (frame itself when it has no parent).
  std::string Root(const std::string& frame) const;

 private:
  struct Link {
    std::string parent;
    bool is_static = false;
    std::vector<std::pair<int64_t, Pose>> samples;  // sorted by time
  };
  // The pose of frame in its chain's root, and the root.
  absl::StatusOr<Pose> ToRoot(const std::string& frame, int64_t stamp_us, std::string* root) const;
  absl::StatusOr<Pose> At(const std::string& child, const Link& link, int64_t stamp_us) const;

  int64_t tolerance_us_;
  std::map<std::string, Link> links_;  // by child frame
};

}  // namespace lidarcast
