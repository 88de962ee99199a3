// The ROS parameters of lidarcast-ros (all private, ~name), their defaults and checks. The
// defaults live in NodeParams' initialisers; ParameterHelp lists them for --help and the docs.
#pragma once

#include <ros/node_handle.h>

#include <string>

#include "absl/status/statusor.h"
#include "lidarcast/client/client.h"
#include "lidarcast/v1/lidarcast.pb.h"

namespace lidarcast::ros_node {

enum class PoseSource { kNone, kTf, kOdometry };

struct NodeParams {
  // The server, as lidarcast-client's --target, --tls_* and --auth_token_file take it.
  std::string target = "localhost:50051";
  std::string tls_ca, tls_cert, tls_key, tls_server_name, auth_token_file;
  // Empty: the frame id of the first cloud.
  std::string sensor_id;
  std::string predictor = "model";
  std::string model, model_for_sensor;
  std::string encoding = "points";  // points or range
  std::string gap_policy = "fill";  // fill or rewarm
  bool latest_wins = true;
  int period_us = 0;  // 0: the model's
  int steps = 5;      // ~prediction/step_1 .. step_<steps> are advertised
  int max_in_flight = 2;
  int max_pending = 1;
  int queue_size = 2;                // of the cloud subscription
  std::string pose_source = "none";  // none, tf or odometry
  std::string fixed_frame = "odom";  // pose_source tf: the sensor's pose in this frame
  double tf_timeout_s = 0.05;
  double reconnect_initial_backoff_s = 0.25;
  double reconnect_max_backoff_s = 2.0;
  double diagnostics_period_s = 1.0;
  double log_throttle_s = 5.0;

  PoseSource poses() const;
};

// Reads every parameter (those not set keep their defaults); INVALID_ARGUMENT naming a value
// out of range.
absl::StatusOr<NodeParams> ReadNodeParams(const ros::NodeHandle& private_handle);
// Checks the values of params.
absl::Status ValidateNodeParams(const NodeParams& params);

// The client's connection options (the PEM and token files read).
absl::StatusOr<client::ClientOptions> ClientOptionsFromParams(const NodeParams& params);
v1::SessionOptions SessionOptionsFromParams(const NodeParams& params);

// One line per parameter: name, default, meaning.
std::string ParameterHelp();

}  // namespace lidarcast::ros_node
