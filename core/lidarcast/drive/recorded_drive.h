// A recorded drive as users have one: a KITTI sequence folder, a folder of PCD or PLY files, or a
// ROS 1 bag of sensor_msgs/PointCloud2. The tools and the client read scans, poses and
// timestamps through it whatever the source.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/geometry/point_cloud.h"
#include "lidarcast/geometry/pose.h"

namespace lidarcast {

struct DriveOptions {
  // ROS bags: the sensor_msgs/PointCloud2 topic; empty: the bag's only one.
  std::string topic;
  // ROS bags: where the sensor's poses come from, a nav_msgs/Odometry topic or a
  // tf2_msgs/TFMessage topic (/tf; /tf_static is read with either); empty: no poses.
  std::string pose_topic;
  // ROS bags: the frame the poses are given in; empty: the Odometry messages' frame, or the top
  // of the sensor frame's TF tree.
  std::string fixed_frame;
};

class RecordedDrive {
 public:
  using ScanReader = std::function<absl::StatusOr<PointCloud>(int frame)>;
  // poses and timestamps_us: empty, or one per frame.
  RecordedDrive(std::string name, int frames, ScanReader read, std::vector<Pose> poses,
                std::vector<int64_t> timestamps_us)
      : name_(std::move(name)),
        frames_(frames),
        read_(std::move(read)),
        poses_(std::move(poses)),
        timestamps_us_(std::move(timestamps_us)) {}

  // What errors and reports call the drive (the file or folder name).
  const std::string& name() const { return name_; }
  int num_frames() const { return frames_; }
  // May be called from several threads at once.
  absl::StatusOr<PointCloud> Scan(int frame) const;
  // The sensor's pose at each scan, in one fixed frame.
  bool has_poses() const { return !poses_.empty(); }
  const std::vector<Pose>& poses() const { return poses_; }
  // Each scan's time, microseconds (KITTI: from the start of the drive; bags: the header stamp).
  bool has_timestamps() const { return !timestamps_us_.empty(); }
  const std::vector<int64_t>& timestamps_us() const { return timestamps_us_; }

 private:
  std::string name_;
  int frames_;
  ScanReader read_;
  std::vector<Pose> poses_;
  std::vector<int64_t> timestamps_us_;
};

// What kind of drive path is: "kitti" (a folder with velodyne/), "files" (a folder of .pcd or
// .ply files), "rosbag" (a file ending in .bag), or an error saying what was found.
absl::StatusOr<std::string> DriveKind(const std::filesystem::path& path);

// A folder of .pcd or .ply files (one scan each, in the order of their names; not both kinds):
// poses from a KITTI-style poses.txt beside them (the sensor's, one line per file) when there is
// one; timestamps from names that are seconds with a decimal point (1317022451.123456.pcd, as
// pcl_ros's bag_to_pcd names them).
absl::StatusOr<RecordedDrive> OpenPointCloudFolder(const std::filesystem::path& dir);

// Any of the above; ROS bags need a build with librosbag-storage-dev (LIDARCAST_WITH_ROSBAG).
absl::StatusOr<RecordedDrive> OpenRecordedDrive(const std::filesystem::path& path,
                                                const DriveOptions& options = {});

// A drive and what reports call it: a sequence id ("08") or the drive's file or folder name.
struct NamedDrive {
  std::string id;
  RecordedDrive drive;
};
// path is a dataset root (a folder with sequences/NN, each a KITTI sequence; sequence_ids picks
// them, empty: every one there) or one drive (OpenRecordedDrive, id its file or folder name,
// sequence_ids must then be empty).
absl::StatusOr<std::vector<NamedDrive>> OpenDrives(const std::filesystem::path& path,
                                                   const std::vector<std::string>& sequence_ids,
                                                   const DriveOptions& options = {});

// Whether this build reads ROS bags.
bool RosbagSupported();

}  // namespace lidarcast
