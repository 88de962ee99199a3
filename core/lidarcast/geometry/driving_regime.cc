#include "lidarcast/geometry/driving_regime.h"

#include <cmath>

namespace lidarcast {

std::vector<std::string> DrivingRegime::Labels() const {
  const char* speed_label = speed == SpeedRegime::kStanding ? "standing"
                            : speed == SpeedRegime::kSlow   ? "slow"
                                                            : "cruising";
  const char* change_label = change == SpeedChange::kBraking        ? "braking"
                             : change == SpeedChange::kAccelerating ? "accelerating"
                                                                    : "steady";
  return {speed_label, change_label, turning ? "turning" : "straight"};
}

std::vector<std::string> DrivingRegimeLabels() {
  return {"standing", "slow",         "cruising", "braking",
          "steady",   "accelerating", "turning",  "straight"};
}

double YawOf(const Pose& motion) {
  const Eigen::Matrix3d& r = motion.linear();
  return std::atan2(r(1, 0), r(0, 0));
}

DrivingRegime ClassifyDrivingRegime(const std::vector<Pose>& motions, double period_s,
                                    const RegimeThresholds& thresholds) {
  DrivingRegime regime;
  const size_t n = motions.size();
  if (n == 0 || !(period_s > 0)) return regime;
  double speed_sum = 0, yaw_sum = 0;
  std::vector<double> speeds(n);
  for (size_t i = 0; i < n; ++i) {
    speeds[i] = motions[i].translation().norm() / period_s;
    speed_sum += speeds[i];
    yaw_sum += YawOf(motions[i]);
  }
  regime.speed_mps = speed_sum / static_cast<double>(n);
  regime.yaw_rate_rad_s = std::abs(yaw_sum) / (period_s * static_cast<double>(n));
  if (n >= 2) {
    // Slope of speed against time (the motions' midpoints), least squares.
    const double mid = 0.5 * static_cast<double>(n - 1);
    double num = 0, den = 0;
    for (size_t i = 0; i < n; ++i) {
      const double x = (static_cast<double>(i) - mid) * period_s;
      num += x * (speeds[i] - regime.speed_mps);
      den += x * x;
    }
    regime.acceleration_mps2 = num / den;
  }
  regime.speed = regime.speed_mps < thresholds.standing_mps ? SpeedRegime::kStanding
                 : regime.speed_mps < thresholds.slow_mps   ? SpeedRegime::kSlow
                                                            : SpeedRegime::kCruising;
  regime.change = regime.acceleration_mps2 <= -thresholds.acceleration_mps2 ? SpeedChange::kBraking
                  : regime.acceleration_mps2 >= thresholds.acceleration_mps2
                      ? SpeedChange::kAccelerating
                      : SpeedChange::kSteady;
  regime.turning = regime.yaw_rate_rad_s > thresholds.yaw_rate_rad_s;
  return regime;
}

}  // namespace lidarcast
