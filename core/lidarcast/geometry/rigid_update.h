// The small-motion algebra that Gauss-Newton registration steps with: the skew matrix of a
// vector and a rigid update from (translation, rotation vector).
#pragma once

#include <Eigen/Geometry>

#include "lidarcast/geometry/pose.h"

namespace lidarcast {

inline Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// The rotation by delta's last three entries (a rotation vector) and the translation by its first
// three.
inline Pose RigidUpdate(const Eigen::Matrix<double, 6, 1>& delta) {
  Pose p = Pose::Identity();
  const Eigen::Vector3d w = delta.tail<3>();
  const double angle = w.norm();
  p.linear() = angle > 1e-12 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                             : Eigen::Matrix3d(Eigen::Matrix3d::Identity() + Skew(w));
  p.translation() = delta.head<3>();
  return p;
}

}  // namespace lidarcast
