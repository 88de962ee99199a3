// lidarcast-ros: a ROS 1 node that predicts a LiDAR's next scans live. It subscribes to the
// sensor's sensor_msgs/PointCloud2 topic (`points`, remap it), streams each scan into the
// sensor's session on a lidarcast-server and publishes the predicted clouds
// (~prediction/step_1 .. step_F, ~prediction/all_steps) and /diagnostics. docs/ROS.md.
#include <ros/ros.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "lidarcast/ros/node_params.h"
#include "lidarcast/ros/prediction_node.h"

namespace {

void PrintHelp() {
  std::printf(
      "lidarcast-ros: predicts a LiDAR's next scans on a lidarcast-server, live under ROS 1.\n\n"
      "  lidarcast-ros points:=/velodyne_points _target:=host:50051\n"
      "  ROS_PACKAGE_PATH=<build>/ros roslaunch lidarcast lidarcast.launch "
      "points:=/velodyne_points\n\n"
      "Topics:\n"
      "  points (sub)                   sensor_msgs/PointCloud2, the sensor's scans\n"
      "  odom (sub)                     nav_msgs/Odometry, with ~pose_source odometry\n"
      "  /tf, /tf_static (sub)          with ~pose_source tf or odometry\n"
      "  ~prediction/step_<k> (pub)     PointCloud2 of step k, stamped scan time + k periods\n"
      "  ~prediction/all_steps (pub)    PointCloud2 of every step, with a uint16 `step` field\n"
      "  /diagnostics (pub)             diagnostic_msgs/DiagnosticArray: drops, latency, state\n\n"
      "Parameters (private, with their defaults):\n%s",
      lidarcast::ros_node::ParameterHelp().c_str());
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) {
      PrintHelp();
      return 0;
    }
  }
  // rosconsole writes to stdout: line by line, also into a log file or a pipe.
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  ros::init(argc, argv, "lidarcast_ros");
  ros::NodeHandle handle;
  ros::NodeHandle private_handle("~");
  absl::StatusOr<lidarcast::ros_node::NodeParams> params =
      lidarcast::ros_node::ReadNodeParams(private_handle);
  if (!params.ok()) {
    ROS_FATAL("lidarcast-ros: %s", std::string(params.status().message()).c_str());
    return 2;
  }
  absl::StatusOr<std::unique_ptr<lidarcast::ros_node::PredictionNode>> node =
      lidarcast::ros_node::PredictionNode::Create(handle, private_handle, *std::move(params));
  if (!node.ok()) {
    ROS_FATAL("lidarcast-ros: %s", std::string(node.status().message()).c_str());
    return 2;
  }
  ros::spin();
  node->reset();
  return 0;
}
