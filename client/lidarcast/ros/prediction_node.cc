#include "lidarcast/ros/prediction_node.h"

#include <diagnostic_msgs/DiagnosticArray.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/ros/cloud_conversion.h"
#include "lidarcast/ros/stamps.h"

namespace lidarcast::ros_node {
namespace {

constexpr char kDiagnosticsName[] = "lidarcast_ros";

Pose ToPose(const geometry_msgs::Transform& t) {
  Pose pose = Pose::Identity();
  pose.linear() = Eigen::Quaterniond(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z)
                      .normalized()
                      .toRotationMatrix();
  pose.translation() = Eigen::Vector3d(t.translation.x, t.translation.y, t.translation.z);
  return pose;
}

// The server's rules for a sensor id: 1 to 128 characters of [A-Za-z0-9._:/-].
bool IsValidSensorId(const std::string& id) {
  if (id.empty() || id.size() > 128) return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == ':' ||
           c == '/' || c == '-';
  });
}

std::chrono::milliseconds Millis(double seconds) {
  return std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000));
}

}  // namespace

absl::StatusOr<std::unique_ptr<PredictionNode>> PredictionNode::Create(
    ros::NodeHandle handle, ros::NodeHandle private_handle, NodeParams params) {
  LIDARCAST_RETURN_IF_ERROR(ValidateNodeParams(params));
  if (!params.sensor_id.empty() && !IsValidSensorId(params.sensor_id)) {
    return absl::InvalidArgumentError("~sensor_id '" + params.sensor_id +
                                      "' is not 1 to 128 characters of [A-Za-z0-9._:/-]");
  }
  LIDARCAST_ASSIGN_OR_RETURN(const client::ClientOptions options, ClientOptionsFromParams(params));
  LIDARCAST_ASSIGN_OR_RETURN(std::unique_ptr<client::Client> client,
                             client::Client::Connect(options));
  return std::unique_ptr<PredictionNode>(new PredictionNode(
      std::move(handle), std::move(private_handle), std::move(params), std::move(client)));
}

PredictionNode::PredictionNode(ros::NodeHandle handle, ros::NodeHandle private_handle,
                               NodeParams params, std::unique_ptr<client::Client> client)
    : params_(std::move(params)),
      handle_(std::move(handle)),
      private_handle_(std::move(private_handle)),
      client_(std::move(client)),
      odometry_buffer_(ros::Duration(10.0)),
      admission_(params_.max_in_flight, params_.max_pending) {
  sensor_id_ = params_.sensor_id;
  if (params_.poses() != PoseSource::kNone) {
    tf_buffer_ = std::make_shared<tf2_ros::Buffer>();
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_, handle_);
  }
  if (params_.poses() == PoseSource::kOdometry) {
    ros::SubscribeOptions options = ros::SubscribeOptions::create<nav_msgs::Odometry>(
        "odom", 50, [this](const nav_msgs::OdometryConstPtr& msg) { OnOdometry(msg); },
        ros::VoidPtr(), &odometry_queue_);
    odometry_subscriber_ = handle_.subscribe(options);
    odometry_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &odometry_queue_);
    odometry_spinner_->start();
  }
  for (int k = 1; k <= params_.steps; ++k) {
    step_publishers_.push_back(private_handle_.advertise<sensor_msgs::PointCloud2>(
        absl::StrCat("prediction/step_", k), 2));
  }
  all_steps_publisher_ =
      private_handle_.advertise<sensor_msgs::PointCloud2>("prediction/all_steps", 2);
  diagnostics_publisher_ = handle_.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 10);
  diagnostics_timer_ = handle_.createWallTimer(ros::WallDuration(params_.diagnostics_period_s),
                                               &PredictionNode::PublishDiagnostics, this);
  sender_ = std::thread([this] { SenderLoop(); });
  cloud_subscriber_ = handle_.subscribe("points", static_cast<uint32_t>(params_.queue_size),
                                        &PredictionNode::OnCloud, this);
  ROS_INFO("lidarcast-ros: %s -> %s, %d steps, at most %d scans in flight",
           cloud_subscriber_.getTopic().c_str(), params_.target.c_str(), params_.steps,
           params_.max_in_flight);
}

PredictionNode::~PredictionNode() {
  cloud_subscriber_.shutdown();
  odometry_subscriber_.shutdown();
  if (odometry_spinner_ != nullptr) odometry_spinner_->stop();
  diagnostics_timer_.stop();
  {
    absl::MutexLock lock(&mutex_);
    stopping_ = true;
  }
  if (sender_.joinable()) sender_.join();
  // The reader thread calls OnAnswer until the stream is closed.
  if (stream_ != nullptr) stream_->Close(std::chrono::milliseconds(1000)).IgnoreError();
  stream_.reset();
}

void PredictionNode::Refuse(const std::string& why) {
  stats_.Update([](NodeCounters& c) { ++c.scans_refused; });
  ROS_WARN_THROTTLE(params_.log_throttle_s, "lidarcast-ros: scan refused: %s", why.c_str());
}

void PredictionNode::OnCloud(const sensor_msgs::PointCloud2ConstPtr& msg) {
  const Clock::time_point received = Clock::now();
  stats_.Update([](NodeCounters& c) { ++c.scans_received; });
  absl::StatusOr<DecodedCloud> decoded = CloudFromPointCloud2(*msg);
  if (!decoded.ok()) {
    Refuse(absl::StrCat("frame '", msg->header.frame_id, "': ", decoded.status().message()));
    return;
  }
  std::string sensor_id;
  {
    absl::ReleasableMutexLock lock(&mutex_);
    if (sensor_frame_.empty()) sensor_frame_ = msg->header.frame_id;
    if (sensor_id_.empty()) sensor_id_ = msg->header.frame_id;
    sensor_id = sensor_id_;
    if (msg->header.frame_id != sensor_frame_) {
      const std::string first = sensor_frame_;
      lock.Release();
      Refuse(absl::StrCat("frame '", msg->header.frame_id, "' is not the sensor's frame '", first,
                          "'"));
      return;
    }
  }
  if (!IsValidSensorId(sensor_id)) {
    Refuse(absl::StrCat("the frame id '", sensor_id,
                        "' is no sensor id (1 to 128 of [A-Za-z0-9._:/-]): set ~sensor_id"));
    return;
  }
  const std::optional<Pose> pose = SensorPose(msg->header.frame_id, msg->header.stamp);
  PendingScan pending;
  pending.origin = {msg->header.stamp, msg->header.frame_id, received};
  pending.scan =
      client::MakeScan(sensor_id, 0, StampMicroseconds(msg->header.stamp), decoded->cloud);
  if (pose.has_value()) client::SetScanPose(*pose, &pending.scan);

  absl::ReleasableMutexLock lock(&mutex_);
  const std::optional<int64_t> previous = stamps_.last_ns();
  switch (stamps_.Observe(StampNanoseconds(msg->header.stamp))) {
    case StampOrder::kRepeated:
      lock.Release();
      Refuse(absl::StrCat("stamp ", msg->header.stamp.toSec(), " repeats the previous scan's"));
      return;
    case StampOrder::kBackward: {
      ros::Time from;
      from.fromNSec(static_cast<uint64_t>(*previous));
      StartNewWindow(from, msg->header.stamp);
      break;
    }
    case StampOrder::kFirst:
    case StampOrder::kForward:
      break;
  }
  // Every scan taken in has its number, so that a dropped one is a gap the server sees.
  pending.scan.set_sequence(next_sequence_++);
  const int dropped = admission_.Offer(std::move(pending));
  const int waiting = admission_.pending();
  stats_.Update([&](NodeCounters& c) {
    c.scans_dropped += dropped;
    c.pending = waiting;
  });
}

void PredictionNode::StartNewWindow(const ros::Time& from, const ros::Time& to) {
  const int dropped = admission_.DropPending();
  stats_.Update([&](NodeCounters& c) {
    ++c.window_restarts;
    c.scans_dropped += dropped;
    c.pending = 0;
  });
  if (tf_buffer_ != nullptr) tf_buffer_->clear();
  odometry_buffer_.clear();
  // The stamps going back tell the server to start the window (and its odometry) again.
  ROS_INFO("lidarcast-ros: time jumped back from %.3f to %.3f: a new window", from.toSec(),
           to.toSec());
}

void PredictionNode::OnOdometry(const nav_msgs::OdometryConstPtr& msg) {
  geometry_msgs::TransformStamped t;
  t.header = msg->header;
  t.child_frame_id = msg->child_frame_id;
  t.transform.translation.x = msg->pose.pose.position.x;
  t.transform.translation.y = msg->pose.pose.position.y;
  t.transform.translation.z = msg->pose.pose.position.z;
  t.transform.rotation = msg->pose.pose.orientation;
  {
    absl::MutexLock lock(&mutex_);
    odometry_frame_ = msg->header.frame_id;
    odometry_child_ = msg->child_frame_id;
  }
  if (!odometry_buffer_.setTransform(t, "odometry")) {
    ROS_WARN_THROTTLE(params_.log_throttle_s, "lidarcast-ros: odometry message refused by tf2");
  }
}

std::optional<Pose> PredictionNode::SensorPose(const std::string& frame, const ros::Time& stamp) {
  if (params_.poses() == PoseSource::kNone) return std::nullopt;
  try {
    if (params_.poses() == PoseSource::kTf) {
      return ToPose(tf_buffer_
                        ->lookupTransform(params_.fixed_frame, frame, stamp,
                                          ros::Duration(params_.tf_timeout_s))
                        .transform);
    }
    // The cloud may come before its stamp's odometry (or before the first): wait for it as
    // tf2_ros waits for /tf.
    std::string odom, child;
    const Clock::time_point give_up = Clock::now() + Millis(params_.tf_timeout_s);
    while (true) {
      {
        absl::MutexLock lock(&mutex_);
        odom = odometry_frame_;
        child = odometry_child_;
      }
      const bool ready = !odom.empty() && odometry_buffer_.canTransform(odom, child, stamp);
      if (ready || Clock::now() >= give_up) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (odom.empty()) {
      stats_.Update([](NodeCounters& c) { ++c.scans_without_pose; });
      ROS_WARN_THROTTLE(params_.log_throttle_s, "lidarcast-ros: no odometry message yet");
      return std::nullopt;
    }
    Pose pose = ToPose(odometry_buffer_.lookupTransform(odom, child, stamp).transform);
    if (child != frame) {
      pose = pose * ToPose(tf_buffer_
                               ->lookupTransform(child, frame, ros::Time(0),
                                                 ros::Duration(params_.tf_timeout_s))
                               .transform);
    }
    return pose;
  } catch (const tf2::TransformException& e) {
    stats_.Update([](NodeCounters& c) { ++c.scans_without_pose; });
    ROS_WARN_THROTTLE(params_.log_throttle_s, "lidarcast-ros: scan sent without a pose: %s",
                      e.what());
    return std::nullopt;
  }
}

bool PredictionNode::WaitBackoff(std::chrono::milliseconds backoff) {
  // The channel's own attempts (at most reconnect_max_backoff apart) end the wait as soon as the
  // server is reachable again; slices of it keep the node quick to stop.
  constexpr std::chrono::milliseconds kSlice{200};
  const Clock::time_point end = Clock::now() + backoff;
  while (true) {
    {
      absl::MutexLock lock(&mutex_);
      if (stopping_) return false;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
    if (left.count() <= 0) return true;
    if (client_->WaitForReady(std::min(left, kSlice)).ok()) return true;
  }
}

absl::Status PredictionNode::EnsureStream(const std::string& sensor_id) {
  bool need_model;
  {
    absl::MutexLock lock(&mutex_);
    need_model = params_.encoding == "range" && model_info_ == nullptr;
  }
  if (need_model) {
    LIDARCAST_ASSIGN_OR_RETURN(v1::ModelInfo info, client_->GetModelInfo());
    absl::MutexLock lock(&mutex_);
    model_info_ = std::make_shared<const v1::ModelInfo>(std::move(info));
  }
  if (stream_ != nullptr) return absl::OkStatus();
  client::SensorStreamOptions options;
  options.sensor_id = sensor_id;
  options.session = SessionOptionsFromParams(params_);
  options.max_outstanding = params_.max_in_flight;
  // One attempt per scan: the node's own backoff waits between them, and scans keep coming.
  options.max_reconnect_attempts = 1;
  LIDARCAST_ASSIGN_OR_RETURN(
      stream_, client::SensorStream::Open(client_.get(), options,
                                          [this](const client::StreamAnswer& a) { OnAnswer(a); }));
  return absl::OkStatus();
}

void PredictionNode::SenderLoop() {
  const std::chrono::milliseconds initial = Millis(params_.reconnect_initial_backoff_s);
  const std::chrono::milliseconds longest = Millis(params_.reconnect_max_backoff_s);
  std::chrono::milliseconds backoff = initial;
  while (true) {
    PendingScan next;
    {
      absl::MutexLock lock(&mutex_);
      const auto ready = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
        return stopping_ || admission_.CanSend();
      };
      mutex_.Await(absl::Condition(&ready));
      if (stopping_) return;
      next = std::move(*admission_.TakeToSend());
      in_flight_[next.scan.sequence()] = next.origin;
      const int in_flight = admission_.in_flight(), waiting = admission_.pending();
      stats_.Update([&](NodeCounters& c) {
        c.in_flight = in_flight;
        c.pending = waiting;
      });
    }
    absl::Status sent = EnsureStream(next.scan.sensor_id());
    if (sent.ok()) sent = stream_->Push(next.scan);
    {
      absl::MutexLock lock(&mutex_);
      if (!sent.ok()) {
        in_flight_.erase(next.scan.sequence());
        admission_.Unsent();
      }
      const int in_flight = admission_.in_flight(), waiting = admission_.pending();
      stats_.Update([&](NodeCounters& c) {
        c.in_flight = in_flight;
        c.pending = waiting;
        if (sent.ok()) {
          ++c.scans_sent;
        } else {
          ++c.scans_dropped;
        }
      });
    }
    if (sent.ok()) {
      backoff = initial;
      continue;
    }
    SetConnection(Connection::kDown, std::string(sent.message()));
    if (!WaitBackoff(client::Jittered(backoff))) return;
    backoff = std::min(longest, backoff * 2);
  }
}

void PredictionNode::OnAnswer(const client::StreamAnswer& answer) {
  ScanOrigin origin;
  {
    absl::MutexLock lock(&mutex_);
    auto it = in_flight_.find(answer.sequence);
    if (it == in_flight_.end()) return;  // not a scan of this node's (cannot happen)
    origin = std::move(it->second);
    in_flight_.erase(it);
    admission_.Answered();
    const int in_flight = admission_.in_flight();
    stats_.Update([&](NodeCounters& c) { c.in_flight = in_flight; });
  }
  const v1::StreamPredictResponse& r = answer.response;
  if (r.has_prediction()) {
    SetConnection(Connection::kUp, "");
    Publish(r.prediction(), origin);
    const double ms =
        std::chrono::duration<double, std::milli>(Clock::now() - origin.received).count();
    stats_.AddLatency(ms);
    stats_.Update([](NodeCounters& c) { ++c.predictions; });
  } else if (r.has_warming_up()) {
    SetConnection(Connection::kUp, "");
    stats_.Update([](NodeCounters& c) { ++c.warming_up; });
  } else if (r.error().code() == static_cast<int>(grpc::StatusCode::ABORTED)) {
    SetConnection(Connection::kUp, "");
    stats_.Update([](NodeCounters& c) { ++c.superseded; });
  } else {
    stats_.Update([](NodeCounters& c) { ++c.errors; });
    if (r.error().code() == static_cast<int>(grpc::StatusCode::UNAVAILABLE)) {
      SetConnection(Connection::kDown, r.error().message());
    } else {
      ROS_WARN_THROTTLE(params_.log_throttle_s, "lidarcast-ros: scan %llu: error %d: %s",
                        static_cast<unsigned long long>(answer.sequence), r.error().code(),
                        r.error().message().c_str());
    }
  }
}

void PredictionNode::Publish(const v1::Prediction& prediction, const ScanOrigin& origin) {
  std::shared_ptr<const v1::ModelInfo> model;
  {
    absl::MutexLock lock(&mutex_);
    model = model_info_;
  }
  absl::StatusOr<std::vector<PointCloud>> clouds =
      client::PredictionClouds(prediction, model != nullptr ? *model : v1::ModelInfo());
  if (!clouds.ok()) {
    stats_.Update([](NodeCounters& c) { ++c.errors; });
    ROS_WARN_THROTTLE(params_.log_throttle_s, "lidarcast-ros: answer %llu not decoded: %s",
                      static_cast<unsigned long long>(prediction.sequence()),
                      std::string(clouds.status().message()).c_str());
    return;
  }
  std_msgs::Header header;
  header.frame_id = origin.frame_id;
  for (int k = 0; k < prediction.frames_size() && k < static_cast<int>(clouds->size()); ++k) {
    const int step = prediction.frames(k).step();
    if (step < 1 || step > static_cast<int>(step_publishers_.size())) {
      absl::MutexLock lock(&mutex_);
      if (!warned_extra_steps_) {
        ROS_WARN(
            "lidarcast-ros: the answers have step %d, beyond ~steps (%d): it is published "
            "only on ~prediction/all_steps",
            step, params_.steps);
        warned_extra_steps_ = true;
      }
      continue;
    }
    header.stamp = StepStamp(origin.stamp, prediction.period_us(), step);
    step_publishers_[step - 1].publish(PointCloud2FromCloud((*clouds)[k], header));
  }
  header.stamp = origin.stamp;
  all_steps_publisher_.publish(PointCloud2FromSteps(*clouds, header));
}

void PredictionNode::SetConnection(Connection c, const std::string& detail) {
  if (!stats_.SetConnection(c, detail)) return;
  if (c == Connection::kUp) {
    ROS_INFO("lidarcast-ros: server %s is answering", params_.target.c_str());
  } else {
    ROS_WARN("lidarcast-ros: server %s is %s (%s); retrying with backoff up to %.1f s",
             params_.target.c_str(), ConnectionName(c), detail.c_str(),
             params_.reconnect_max_backoff_s);
  }
}

void PredictionNode::PublishDiagnostics(const ros::WallTimerEvent&) {
  std::string sensor;
  {
    absl::MutexLock lock(&mutex_);
    sensor = sensor_id_;
  }
  diagnostic_msgs::DiagnosticArray array;
  array.header.stamp = ros::Time::now();
  array.status.push_back(
      stats_.TakeReport(absl::StrCat(kDiagnosticsName, ": ", ros::this_node::getName()), sensor));
  diagnostics_publisher_.publish(array);
}

}  // namespace lidarcast::ros_node
