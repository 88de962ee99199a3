<?xml version="1.0"?>
<!-- Makes lidarcast-ros and its launch file a ROS package for roslaunch and rosrun: the build
     puts this file, the launch file and the executable together in build/ros/lidarcast. -->
<package format="2">
  <name>lidarcast</name>
  <version>0.1.0</version>
  <description>Predicted LiDAR scans from a lidarcast-server, as a ROS 1 node</description>
  <maintainer email="lidarcast@localhost">lidarcast</maintainer>
  <license>unspecified</license>
  <buildtool_depend>cmake</buildtool_depend>
  <depend>roscpp</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>tf2_ros</depend>
</package>
