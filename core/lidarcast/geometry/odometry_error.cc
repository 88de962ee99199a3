#include "lidarcast/geometry/odometry_error.h"

#include <algorithm>
#include <cmath>

namespace lidarcast {
namespace {

double AngleOf(const Pose& error) {
  return std::acos(std::clamp((error.linear().trace() - 1.0) / 2.0, -1.0, 1.0));
}

}  // namespace

OdometryError CompareOdometry(const std::vector<Pose>& truth, const std::vector<Pose>& estimate,
                              const std::vector<double>& lengths_m) {
  OdometryError e;
  const size_t n = std::min(truth.size(), estimate.size());
  if (n < 2) return e;
  std::vector<double> distance(n, 0.0);  // along the true path
  for (size_t f = 1; f < n; ++f)
    distance[f] = distance[f - 1] + (truth[f].translation() - truth[f - 1].translation()).norm();
  double t_sum = 0, r_sum = 0;
  for (size_t first = 0; first < n; ++first) {
    for (double length : lengths_m) {
      size_t last = first;
      while (last < n && distance[last] < distance[first] + length) ++last;
      if (last >= n) continue;
      const Pose error = (estimate[first].inverse() * estimate[last]).inverse() *
                         (truth[first].inverse() * truth[last]);
      t_sum += error.translation().norm() / length;
      r_sum += AngleOf(error) / length;
      ++e.segments;
    }
  }
  if (e.segments > 0) {
    e.translation_percent = 100.0 * t_sum / e.segments;
    e.rotation_deg_per_100m = 100.0 * (r_sum / e.segments) * 180.0 / M_PI;
  }
  double ft = 0, fr = 0;
  for (size_t f = 0; f + 1 < n; ++f) {
    const Pose error =
        (estimate[f].inverse() * estimate[f + 1]).inverse() * (truth[f].inverse() * truth[f + 1]);
    ft += error.translation().norm();
    fr += AngleOf(error);
  }
  e.frames = static_cast<int>(n - 1);
  e.frame_translation_m = ft / e.frames;
  e.frame_rotation_deg = fr / e.frames * 180.0 / M_PI;
  return e;
}

}  // namespace lidarcast
