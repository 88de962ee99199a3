// lidarcast-ros's node: takes a sensor's sensor_msgs/PointCloud2 scans (topic `points`), streams
// them into the sensor's session on a lidarcast-server and publishes every answer as one cloud per
// predicted step (~prediction/step_k, stamped with the scan's time plus k periods, in the scan's
// frame) and one of all steps with a `step` field (~prediction/all_steps). Poses, optional, come
// from /tf or a nav_msgs/Odometry topic (`odom`). Counters and latency go to /diagnostics.
//
// Threads: ROS's spinner runs the cloud subscription and the diagnostics timer; the node's own
// spinner the odometry subscription; the node's sender thread sends scans (and waits out the
// server's absence); the stream's reader thread runs OnAnswer and publishes.
#pragma once

#include <nav_msgs/Odometry.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2/buffer_core.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "lidarcast/client/client.h"
#include "lidarcast/client/sensor_stream.h"
#include "lidarcast/ros/node_params.h"
#include "lidarcast/ros/node_stats.h"
#include "lidarcast/ros/scan_admission.h"
#include "lidarcast/ros/time_jump.h"

namespace lidarcast::ros_node {

class PredictionNode {
 public:
  // Subscribes, advertises and starts the sender; the server may still be absent.
  static absl::StatusOr<std::unique_ptr<PredictionNode>> Create(ros::NodeHandle handle,
                                                                ros::NodeHandle private_handle,
                                                                NodeParams params);
  ~PredictionNode();

  NodeCounters counters() const { return stats_.counters(); }

 private:
  using Clock = std::chrono::steady_clock;
  // What an answer needs of its scan.
  struct ScanOrigin {
    ros::Time stamp;
    std::string frame_id;
    Clock::time_point received;
  };
  struct PendingScan {
    v1::Scan scan;
    ScanOrigin origin;
  };

  PredictionNode(ros::NodeHandle handle, ros::NodeHandle private_handle, NodeParams params,
                 std::unique_ptr<client::Client> client);
  void OnCloud(const sensor_msgs::PointCloud2ConstPtr& msg);
  void OnOdometry(const nav_msgs::OdometryConstPtr& msg);
  // The sensor's pose at the stamp, when pose_source gives one.
  std::optional<Pose> SensorPose(const std::string& frame, const ros::Time& stamp);
  void Refuse(const std::string& why);
  void StartNewWindow(const ros::Time& from, const ros::Time& to)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);

  void SenderLoop();
  // Opens the stream (and, for range answers, reads the model's geometry); sender thread only.
  absl::Status EnsureStream(const std::string& sensor_id);
  // Until the backoff passes or the server is reachable; false when the node stops.
  bool WaitBackoff(std::chrono::milliseconds backoff);
  void OnAnswer(const client::StreamAnswer& answer);
  void Publish(const v1::Prediction& prediction, const ScanOrigin& origin);
  void SetConnection(Connection c, const std::string& detail);
  void PublishDiagnostics(const ros::WallTimerEvent& event);

  const NodeParams params_;
  ros::NodeHandle handle_, private_handle_;
  const std::unique_ptr<client::Client> client_;
  NodeStats stats_;

  std::shared_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  tf2::BufferCore odometry_buffer_;  // nav_msgs/Odometry as transforms, interpolated
  // Odometry has a thread of its own: a cloud's callback waits for its stamp's odometry.
  ros::CallbackQueue odometry_queue_;
  std::unique_ptr<ros::AsyncSpinner> odometry_spinner_;

  ros::Subscriber cloud_subscriber_, odometry_subscriber_;
  std::vector<ros::Publisher> step_publishers_;  // step_publishers_[k]: step k + 1
  ros::Publisher all_steps_publisher_, diagnostics_publisher_;
  ros::WallTimer diagnostics_timer_;

  mutable absl::Mutex mutex_;
  bool stopping_ ABSL_GUARDED_BY(mutex_) = false;
  ScanAdmission<PendingScan> admission_ ABSL_GUARDED_BY(mutex_);
  std::map<uint64_t, ScanOrigin> in_flight_ ABSL_GUARDED_BY(mutex_);  // by sequence
  TimeJumpDetector stamps_ ABSL_GUARDED_BY(mutex_);
  uint64_t next_sequence_ ABSL_GUARDED_BY(mutex_) = 1;
  std::string sensor_id_ ABSL_GUARDED_BY(mutex_);     // the parameter, or the first frame id
  std::string sensor_frame_ ABSL_GUARDED_BY(mutex_);  // the first cloud's frame id
  std::string odometry_frame_ ABSL_GUARDED_BY(mutex_), odometry_child_ ABSL_GUARDED_BY(mutex_);
  std::shared_ptr<const v1::ModelInfo> model_info_ ABSL_GUARDED_BY(mutex_);
  bool warned_extra_steps_ ABSL_GUARDED_BY(mutex_) = false;

  // Sender thread only: the stream is opened and closed there (its reader calls OnAnswer).
  std::unique_ptr<client::SensorStream> stream_;
  std::thread sender_;
};

}  // namespace lidarcast::ros_node
