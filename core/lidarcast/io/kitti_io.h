// Files of the KITTI Odometry layout: velodyne scans (.bin), poses.txt, times.txt, calib.txt.
// Every error names the file and, for text files, the line.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "lidarcast/geometry/point_cloud.h"
#include "lidarcast/geometry/pose.h"

namespace lidarcast {

// Little-endian float32 records (x, y, z, reflectance), 16 bytes per point.
absl::StatusOr<PointCloud> ReadKittiScan(const std::filesystem::path& path);
// Writes intensity 0 where the cloud has none.
absl::Status WriteKittiScan(const std::filesystem::path& path, const PointCloud& cloud);

absl::StatusOr<std::vector<Pose>> ReadPoses(const std::filesystem::path& path);
absl::Status WritePoses(const std::filesystem::path& path, const std::vector<Pose>& poses);

// Seconds since the start of the sequence, one per line.
absl::StatusOr<std::vector<double>> ReadTimes(const std::filesystem::path& path);
absl::Status WriteTimes(const std::filesystem::path& path, const std::vector<double>& times);

// calib.txt: lines "KEY: 12 numbers" (P0..P3, Tr). Tr maps velodyne to camera-0 coordinates.
struct KittiCalib {
  std::map<std::string, Eigen::Matrix<double, 3, 4>> matrices;
  bool has_velo_to_cam() const { return matrices.count("Tr") > 0; }
  Pose velo_to_cam() const;  // identity when there is no Tr
};
absl::StatusOr<KittiCalib> ReadCalib(const std::filesystem::path& path);
absl::Status WriteCalib(const std::filesystem::path& path, const KittiCalib& calib);

// KITTI's ground-truth poses are those of camera 0; this gives the LiDAR's, Tr^-1 * T * Tr.
std::vector<Pose> CameraPosesToLidar(const std::vector<Pose>& camera_poses,
                                     const KittiCalib& calib);

}  // namespace lidarcast
