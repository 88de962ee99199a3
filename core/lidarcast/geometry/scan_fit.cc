#include "lidarcast/geometry/scan_fit.h"

#include <cmath>

namespace lidarcast {

double ScanFit::OutsideFovShare() const {
  return points > 0 ? static_cast<double>(outside_fov) / static_cast<double>(points) : 0.0;
}

double ScanFit::BeyondRangeShare() const {
  return points > 0 ? static_cast<double>(beyond_range) / static_cast<double>(points) : 0.0;
}

ScanFit MeasureScanFit(const PointCloud& cloud, const SensorConfig& sensor, double tolerance_deg) {
  constexpr double kDegree = M_PI / 180.0;
  // Elevation compared through its tangent (z against the horizontal distance), no atan per point.
  const double up = std::min((sensor.fov_up_deg + tolerance_deg) * kDegree, 89.0 * kDegree);
  const double down = std::max((sensor.fov_down_deg - tolerance_deg) * kDegree, -89.0 * kDegree);
  const float tan_up = static_cast<float>(std::tan(up));
  const float tan_down = static_cast<float>(std::tan(down));
  const float max_sq = static_cast<float>(sensor.max_range_m * sensor.max_range_m);
  ScanFit fit;
  for (const Eigen::Vector3f& p : cloud.points) {
    const float horizontal_sq = p.x() * p.x() + p.y() * p.y();
    const float sq = horizontal_sq + p.z() * p.z();
    if (!std::isfinite(sq) || sq <= 0.0f) continue;
    ++fit.points;
    const float horizontal = std::sqrt(horizontal_sq);
    fit.outside_fov += p.z() > tan_up * horizontal || p.z() < tan_down * horizontal;
    fit.beyond_range += sq > max_sq;
  }
  return fit;
}

}  // namespace lidarcast
