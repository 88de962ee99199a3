// A LiDAR scan: points in the sensor frame and, optionally, one intensity per point.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

namespace lidarcast {

struct PointCloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<float> intensity;  // empty, or one value per point

  size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
  bool has_intensity() const { return !intensity.empty() && intensity.size() == points.size(); }
  void clear() {
    points.clear();
    intensity.clear();
  }
};

}  // namespace lidarcast
