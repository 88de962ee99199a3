// One sequence of the KITTI Odometry layout: sequences/NN/{velodyne/NNNNNN.bin, poses.txt,
// times.txt, calib.txt}. Poses may also come from the official poses/NN.txt beside sequences/.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "lidarcast/geometry/point_cloud.h"
#include "lidarcast/io/kitti_io.h"

namespace lidarcast {

class KittiSequence {
 public:
  // sequence_dir is the folder that holds velodyne/ (e.g. dataset/sequences/08).
  static absl::StatusOr<KittiSequence> Open(const std::filesystem::path& sequence_dir);
  // dataset_root is the folder that holds sequences/.
  static absl::StatusOr<KittiSequence> Open(const std::filesystem::path& dataset_root,
                                            absl::string_view sequence_id);

  const std::string& id() const { return id_; }
  const std::filesystem::path& dir() const { return dir_; }
  int num_frames() const { return static_cast<int>(scan_paths_.size()); }
  const std::filesystem::path& scan_path(int frame) const { return scan_paths_[frame]; }
  absl::StatusOr<PointCloud> Scan(int frame) const;

  bool has_poses() const { return !poses_.empty(); }
  // As stored in the file (for real KITTI: camera-0 poses; see CameraPosesToLidar).
  const std::vector<Pose>& poses() const { return poses_; }
  // The LiDAR's poses: the stored ones moved into the LiDAR frame with calib.txt when there is one.
  std::vector<Pose> lidar_poses() const;
  bool has_times() const { return !times_.empty(); }
  const std::vector<double>& times() const { return times_; }
  bool has_calib() const { return has_calib_; }
  const KittiCalib& calib() const { return calib_; }

 private:
  std::string id_;
  std::filesystem::path dir_;
  std::vector<std::filesystem::path> scan_paths_;
  std::vector<Pose> poses_;
  std::vector<double> times_;
  KittiCalib calib_;
  bool has_calib_ = false;
};

// "00-05,08,10" -> {"00","01",...,"05","08","10"}; ids are printed with two digits.
absl::StatusOr<std::vector<std::string>> ParseSequenceList(absl::string_view spec);
// The sequence folders present under dataset_root/sequences, sorted.
absl::StatusOr<std::vector<std::string>> ListSequences(const std::filesystem::path& dataset_root);

}  // namespace lidarcast
