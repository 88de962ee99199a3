// What the ego vehicle does over a stretch of frames, from its frame-to-frame motions: how fast it
// goes (standing, slow, cruising), whether it brakes or accelerates, whether it turns. The
// evaluation groups its windows by these labels, and a fusion model's gate reads the speed.
#pragma once

#include <string>
#include <vector>

#include "lidarcast/geometry/pose.h"

namespace lidarcast {

struct RegimeThresholds {
  double standing_mps = 0.5;  // below: standing
  double slow_mps = 3.0;      // below: slow, else cruising
  // Braking or accelerating where the speed's least-squares slope over the stretch is steeper.
  double acceleration_mps2 = 1.0;
  // Turning where the heading changes faster than this on average over the stretch (0.1 rad/s:
  // a right-angle turn taken in 15 s or less).
  double yaw_rate_rad_s = 0.1;
};

enum class SpeedRegime { kStanding, kSlow, kCruising };
enum class SpeedChange { kBraking, kSteady, kAccelerating };

struct DrivingRegime {
  SpeedRegime speed = SpeedRegime::kStanding;
  SpeedChange change = SpeedChange::kSteady;
  bool turning = false;
  double speed_mps = 0.0;          // mean over the stretch
  double acceleration_mps2 = 0.0;  // the speed's least-squares slope
  double yaw_rate_rad_s = 0.0;     // net heading change over the stretch's duration, absolute

  // One label per axis: {"standing"|"slow"|"cruising", "braking"|"steady"|"accelerating",
  // "turning"|"straight"}.
  std::vector<std::string> Labels() const;
};

// Every label Labels() can give, in table order.
std::vector<std::string> DrivingRegimeLabels();

// motions[i]: frame i + 1 in frame i's coordinates (the sensor's x forward, z up), each over
// period_s seconds. No motion at all: standing.
DrivingRegime ClassifyDrivingRegime(const std::vector<Pose>& motions, double period_s,
                                    const RegimeThresholds& thresholds = {});

// The heading change of a motion about the sensor's z axis (rad, left positive).
double YawOf(const Pose& motion);

}  // namespace lidarcast
