#include "lidarcast/drive/rosbag_drive.h"

#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_msgs/TFMessage.h>

#include <Eigen/Geometry>
#include <exception>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/synchronization/mutex.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/drive/transform_buffer.h"
#include "lidarcast/io/point_cloud2.h"

namespace lidarcast {
namespace {

constexpr char kPointCloud2[] = "sensor_msgs/PointCloud2";
constexpr char kOdometry[] = "nav_msgs/Odometry";
constexpr char kTfMessage[] = "tf2_msgs/TFMessage";

int64_t Microseconds(const ros::Time& t) {
  return static_cast<int64_t>(t.sec) * 1'000'000 + static_cast<int64_t>(t.nsec / 1000);
}

Pose ToPose(const geometry_msgs::Point& p, const geometry_msgs::Quaternion& q) {
  Pose pose = Pose::Identity();
  pose.linear() = Eigen::Quaterniond(q.w, q.x, q.y, q.z).normalized().toRotationMatrix();
  pose.translation() = Eigen::Vector3d(p.x, p.y, p.z);
  return pose;
}

// The bag and the messages of the cloud topic; rosbag reads are not thread-safe.
struct OpenBag {
  absl::Mutex mutex;
  rosbag::Bag bag ABSL_GUARDED_BY(mutex);
  std::unique_ptr<rosbag::View> view ABSL_GUARDED_BY(mutex);
  std::vector<rosbag::MessageInstance> clouds ABSL_GUARDED_BY(mutex);
};

absl::Status AddTransforms(const tf2_msgs::TFMessage& msg, bool is_static, TransformBuffer* tf) {
  for (const geometry_msgs::TransformStamped& t : msg.transforms) {
    const geometry_msgs::Vector3& v = t.transform.translation;
    geometry_msgs::Point p;
    p.x = v.x, p.y = v.y, p.z = v.z;
    LIDARCAST_RETURN_IF_ERROR(tf->Add(t.header.frame_id, t.child_frame_id,
                                      Microseconds(t.header.stamp), ToPose(p, t.transform.rotation),
                                      is_static));
  }
  return absl::OkStatus();
}

absl::StatusOr<RecordedDrive> Open(const std::filesystem::path& path, const DriveOptions& options) {
  const std::string name = path.string();
  auto open = std::make_shared<OpenBag>();
  absl::MutexLock lock(&open->mutex);
  open->bag.open(name, rosbag::bagmode::Read);
  std::string topic = options.topic;
  std::vector<std::string> cloud_topics;
  std::string pose_type;
  bool has_tf_static = false;
  {
    rosbag::View all(open->bag);
    for (const rosbag::ConnectionInfo* c : all.getConnections()) {
      if (c->datatype == kPointCloud2) cloud_topics.push_back(c->topic);
      if (c->topic == options.pose_topic) pose_type = c->datatype;
      if (c->topic == "/tf_static" && c->datatype == kTfMessage) has_tf_static = true;
    }
  }
  std::sort(cloud_topics.begin(), cloud_topics.end());
  cloud_topics.erase(std::unique(cloud_topics.begin(), cloud_topics.end()), cloud_topics.end());
  if (topic.empty()) {
    if (cloud_topics.size() != 1) {
      return absl::InvalidArgumentError(
          absl::StrCat(name, ": ", cloud_topics.size(), " ", kPointCloud2, " topics (",
                       absl::StrJoin(cloud_topics, ", "), "); name one with --topic"));
    }
    topic = cloud_topics.front();
  } else if (std::find(cloud_topics.begin(), cloud_topics.end(), topic) == cloud_topics.end()) {
    return absl::NotFoundError(absl::StrCat(name, ": no ", kPointCloud2, " topic '", topic,
                                            "' (there are: ", absl::StrJoin(cloud_topics, ", "),
                                            ")"));
  }
  if (!options.pose_topic.empty() && pose_type != kOdometry && pose_type != kTfMessage) {
    return absl::InvalidArgumentError(absl::StrCat(
        name, ": the pose topic '", options.pose_topic, "' ",
        pose_type.empty()
            ? std::string("is not in the bag")
            : absl::StrCat("is ", pose_type, ", not ", kOdometry, " or ", kTfMessage)));
  }

  // The clouds: their stamps and frames now, their points when a scan is read.
  open->view = std::make_unique<rosbag::View>(open->bag, rosbag::TopicQuery(topic));
  std::vector<int64_t> stamps;
  std::vector<std::string> frames;
  for (const rosbag::MessageInstance& m : *open->view) {
    const sensor_msgs::PointCloud2::ConstPtr msg = m.instantiate<sensor_msgs::PointCloud2>();
    if (!msg) continue;
    open->clouds.push_back(m);
    stamps.push_back(Microseconds(msg->header.stamp));
    frames.push_back(msg->header.frame_id);
  }
  if (open->clouds.empty()) {
    return absl::NotFoundError(absl::StrCat(name, ": no messages on '", topic, "'"));
  }

  std::vector<Pose> poses;
  if (!options.pose_topic.empty()) {
    TransformBuffer tf;
    std::string fixed = options.fixed_frame;
    std::vector<std::string> topics = {options.pose_topic};
    if (has_tf_static) topics.push_back("/tf_static");
    rosbag::View pose_view(open->bag, rosbag::TopicQuery(topics));
    for (const rosbag::MessageInstance& m : pose_view) {
      if (m.getTopic() == "/tf_static") {
        if (auto msg = m.instantiate<tf2_msgs::TFMessage>()) {
          LIDARCAST_RETURN_IF_ERROR(AddTransforms(*msg, true, &tf));
        }
      } else if (pose_type == kTfMessage) {
        if (auto msg = m.instantiate<tf2_msgs::TFMessage>()) {
          LIDARCAST_RETURN_IF_ERROR(AddTransforms(*msg, false, &tf));
        }
      } else if (auto msg = m.instantiate<nav_msgs::Odometry>()) {
        if (fixed.empty()) fixed = msg->header.frame_id;
        LIDARCAST_RETURN_IF_ERROR(
            tf.Add(msg->header.frame_id, msg->child_frame_id, Microseconds(msg->header.stamp),
                   ToPose(msg->pose.pose.position, msg->pose.pose.orientation), false));
      }
    }
    for (size_t i = 0; i < stamps.size(); ++i) {
      const std::string frame_fixed = fixed.empty() ? tf.Root(frames[i]) : fixed;
      absl::StatusOr<Pose> pose =
          frame_fixed == frames[i]
              ? absl::NotFoundError(absl::StrCat("the sensor frame '", frames[i],
                                                 "' has no transform to any other"))
              : tf.Lookup(frame_fixed, frames[i], stamps[i]);
      if (!pose.ok()) {
        return absl::Status(
            pose.status().code(),
            absl::StrCat(name, ": the pose of cloud ", i, " on '", topic, "' from '",
                         options.pose_topic, "': ", pose.status().message()));
      }
      poses.push_back(*pose);
    }
  }

  const int count = static_cast<int>(open->clouds.size());
  auto read = [open, name, topic](int f) -> absl::StatusOr<PointCloud> {
    sensor_msgs::PointCloud2::ConstPtr msg;
    try {
      absl::MutexLock lock(&open->mutex);
      msg = open->clouds[f].instantiate<sensor_msgs::PointCloud2>();
    } catch (const std::exception& e) {
      return absl::DataLossError(
          absl::StrCat(name, ": cloud ", f, " on '", topic, "': ", e.what()));
    }
    if (!msg) return absl::DataLossError(absl::StrCat(name, ": cloud ", f, " on '", topic, "'"));
    absl::StatusOr<PointCloud> cloud = DecodePointCloud2Message(*msg);
    if (!cloud.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat(name, ": cloud ", f, " on '", topic, "' (stamp ", msg->header.stamp.sec, ".",
                       msg->header.stamp.nsec, " s): ", cloud.status().message()));
    }
    return cloud;
  };
  return RecordedDrive(name, count, std::move(read), std::move(poses), std::move(stamps));
}

}  // namespace

absl::StatusOr<RecordedDrive> OpenRosbagDrive(const std::filesystem::path& path,
                                              const DriveOptions& options) {
  try {
    return Open(path, options);
  } catch (const std::exception& e) {
    return absl::DataLossError(absl::StrCat(path.string(), ": not a readable ROS bag: ", e.what()));
  }
}

}  // namespace lidarcast
