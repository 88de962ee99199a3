#include "lidarcast/cli/drive_flags.h"

#include <string>

#include "absl/flags/flag.h"

ABSL_FLAG(std::string, topic, "",
          "ROS bags: the sensor_msgs/PointCloud2 topic (empty: the bag's only one)");
ABSL_FLAG(std::string, pose_topic, "",
          "ROS bags: poses from this nav_msgs/Odometry topic or tf2_msgs/TFMessage topic (/tf, "
          "with /tf_static); empty: no poses from the bag");
ABSL_FLAG(std::string, fixed_frame, "",
          "ROS bags: the frame of the poses (empty: the Odometry messages' frame, or the top of "
          "the sensor frame's TF tree)");

namespace lidarcast::tools {

DriveOptions DriveOptionsFromFlags() {
  DriveOptions o;
  o.topic = absl::GetFlag(FLAGS_topic);
  o.pose_topic = absl::GetFlag(FLAGS_pose_topic);
  o.fixed_frame = absl::GetFlag(FLAGS_fixed_frame);
  return o;
}

const char* DriveInputsHelp() {
  return "A drive is a KITTI sequence folder (velodyne/*.bin, poses.txt, times.txt), a folder of\n"
         ".pcd or .ply files (one scan each, in name order; poses.txt beside them gives poses),\n"
         "or a ROS 1 bag of sensor_msgs/PointCloud2 (--topic, --pose_topic, --fixed_frame).\n";
}

}  // namespace lidarcast::tools
