// A sensor's pose in the world: a rigid transform (KITTI stores the first three rows of its 4x4
// matrix, 12 numbers per line; see lidarcast/io/kitti_io.h).
#pragma once

#include <Eigen/Geometry>

namespace lidarcast {

using Pose = Eigen::Isometry3d;

}  // namespace lidarcast
