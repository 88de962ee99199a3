<!-- lidarcast-ros: predicted LiDAR scans from a lidarcast-server, live.
     roslaunch lidarcast lidarcast.launch points:=/velodyne_points target:=host:50051
     Every parameter and topic: docs/ROS.md. -->
<launch>
  <arg name="points" default="/velodyne_points" doc="the sensor's sensor_msgs/PointCloud2 topic"/>
  <arg name="target" default="localhost:50051" doc="the lidarcast-server (host:port)"/>
  <arg name="sensor_id" default="" doc="the sensor's session id (empty: the cloud's frame id)"/>
  <arg name="predictor" default="tcnet" doc="tcnet, constant_velocity, ray_tracing or identity"/>
  <arg name="pose_source" default="none" doc="none, tf (fixed_frame) or odometry (odom)"/>
  <arg name="fixed_frame" default="odom" doc="pose_source tf: the frame the poses are in"/>
  <arg name="odom" default="/odom" doc="pose_source odometry: the nav_msgs/Odometry topic"/>
  <arg name="tls_ca" default="" doc="PEM CA bundle: TLS to the server"/>
  <arg name="auth_token_file" default="" doc="file holding the bearer token"/>
  <arg name="max_in_flight" default="2" doc="scans sent and not answered at most"/>
  <arg name="diagnostics_period" default="1.0" doc="seconds between /diagnostics"/>

  <node pkg="lidarcast" type="lidarcast-ros" name="lidarcast_ros" output="screen" required="false"
        respawn="true" respawn_delay="2">
    <remap from="points" to="$(arg points)"/>
    <remap from="odom" to="$(arg odom)"/>
    <param name="target" value="$(arg target)"/>
    <param name="sensor_id" value="$(arg sensor_id)"/>
    <param name="predictor" value="$(arg predictor)"/>
    <param name="pose_source" value="$(arg pose_source)"/>
    <param name="fixed_frame" value="$(arg fixed_frame)"/>
    <param name="tls_ca" value="$(arg tls_ca)"/>
    <param name="auth_token_file" value="$(arg auth_token_file)"/>
    <param name="max_in_flight" value="$(arg max_in_flight)"/>
    <param name="diagnostics_period" value="$(arg diagnostics_period)"/>
  </node>
</launch>
