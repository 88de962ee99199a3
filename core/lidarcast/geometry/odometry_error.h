// How far an odometry is from the true poses: KITTI's relative errors (over every segment of the
// given path lengths, translation in % of the length and rotation in degrees per 100 m) and the
// error of each frame-to-frame motion.
#pragma once

#include <vector>

#include "lidarcast/geometry/pose.h"

namespace lidarcast {

struct OdometryError {
  int segments = 0;  // segments of the lengths that the drive covers
  double translation_percent = 0.0;
  double rotation_deg_per_100m = 0.0;
  int frames = 0;                    // frame-to-frame motions compared
  double frame_translation_m = 0.0;  // mean norm of the motions' translation error
  double frame_rotation_deg = 0.0;   // mean angle of the motions' rotation error
};

// truth and estimate: one pose per frame, each in its own world frame. Segments start at every
// frame (KITTI's tool: every tenth, over longer drives).
OdometryError CompareOdometry(const std::vector<Pose>& truth, const std::vector<Pose>& estimate,
                              const std::vector<double>& lengths_m);

}  // namespace lidarcast
