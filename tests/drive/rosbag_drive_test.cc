// ROS 1 bags written by Debian's rosbag library, read back as drives.
#include "lidarcast/drive/rosbag_drive.h"

#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_msgs/TFMessage.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstring>

#include "lidarcast/base/file_util.h"
#include "lidarcast/io/scalar_field.h"
#include "test_paths.h"

namespace lidarcast {
namespace {

namespace fs = std::filesystem;

constexpr int kClouds = 5;

ros::Time Stamp(double s) { return ros::Time(s); }

// Points (k + 1 + frame, k, -1) for k < 4, with intensity, ring and time: Velodyne's driver
// layout (x y z intensity ring time, 22 bytes) or, big endian, Ouster's order with padding.
sensor_msgs::PointCloud2 Cloud(int frame, bool ouster) {
  sensor_msgs::PointCloud2 m;
  m.header.stamp = Stamp(100.0 + 0.1 * frame);
  m.header.frame_id = ouster ? "os_sensor" : "velodyne";
  m.height = 1;
  m.width = 4;
  m.is_bigendian = ouster;
  const auto field = [&](const char* name, uint32_t offset, uint8_t type) {
    sensor_msgs::PointField f;
    f.name = name;
    f.offset = offset;
    f.datatype = type;
    f.count = 1;
    m.fields.push_back(f);
  };
  struct Slot {
    uint32_t offset;
    ScalarType type;
  };
  Slot x, y, z, intensity;
  if (ouster) {
    field("t", 0, sensor_msgs::PointField::UINT32);
    field("intensity", 4, sensor_msgs::PointField::FLOAT32);
    field("z", 8, sensor_msgs::PointField::FLOAT32);
    field("x", 16, sensor_msgs::PointField::FLOAT32);
    field("y", 20, sensor_msgs::PointField::FLOAT32);
    field("ring", 24, sensor_msgs::PointField::UINT16);
    x = {16, ScalarType::kFloat32}, y = {20, ScalarType::kFloat32};
    z = {8, ScalarType::kFloat32}, intensity = {4, ScalarType::kFloat32};
    m.point_step = 32;
  } else {
    field("x", 0, sensor_msgs::PointField::FLOAT32);
    field("y", 4, sensor_msgs::PointField::FLOAT32);
    field("z", 8, sensor_msgs::PointField::FLOAT32);
    field("intensity", 12, sensor_msgs::PointField::FLOAT32);
    field("ring", 16, sensor_msgs::PointField::UINT16);
    field("time", 18, sensor_msgs::PointField::FLOAT32);
    x = {0, ScalarType::kFloat32}, y = {4, ScalarType::kFloat32};
    z = {8, ScalarType::kFloat32}, intensity = {12, ScalarType::kFloat32};
    m.point_step = 22;
  }
  m.row_step = m.width * m.point_step;
  m.data.assign(m.row_step, 0);
  for (uint32_t k = 0; k < m.width; ++k) {
    uint8_t* p = m.data.data() + k * m.point_step;
    const auto put = [&](Slot s, double v) {
      StoreScalar(v, s.type, p + s.offset);
      if (ouster) std::reverse(p + s.offset, p + s.offset + ScalarSize(s.type));
    };
    put(x, k + 1 + frame);
    put(y, k);
    put(z, -1);
    put(intensity, 10 * k);
  }
  return m;
}

geometry_msgs::TransformStamped Transform(const std::string& parent, const std::string& child,
                                          double stamp, const Pose& pose) {
  geometry_msgs::TransformStamped t;
  t.header.stamp = Stamp(stamp);
  t.header.frame_id = parent;
  t.child_frame_id = child;
  const Eigen::Quaterniond q(pose.rotation());
  t.transform.rotation.w = q.w(), t.transform.rotation.x = q.x();
  t.transform.rotation.y = q.y(), t.transform.rotation.z = q.z();
  t.transform.translation.x = pose.translation().x();
  t.transform.translation.y = pose.translation().y();
  t.transform.translation.z = pose.translation().z();
  return t;
}

// The vehicle drives along x at 10 m/s, turning at 0.5 rad/s; the LiDAR is mounted 1.8 m up.
Pose BaseAt(double t) {
  Pose p = Pose::Identity();
  p.linear() = Eigen::AngleAxisd(0.5 * (t - 100), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  p.translation() = Eigen::Vector3d(10 * (t - 100), 0, 0);
  return p;
}
Pose Mount() {
  Pose p = Pose::Identity();
  p.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()).toRotationMatrix();
  p.translation() = Eigen::Vector3d(0.3, 0, 1.8);
  return p;
}

class RosbagDriveTest : public testing::TempDirTest {
 protected:
  void SetUp() override {
    TempDirTest::SetUp();
    bag_ = dir() / "drive.bag";
    rosbag::Bag bag(bag_.string(), rosbag::bagmode::Write);
    tf2_msgs::TFMessage mount;
    mount.transforms.push_back(Transform("base_link", "velodyne", 99.0, Mount()));
    bag.write("/tf_static", Stamp(99.0), mount);
    for (int i = 0; i <= 12; ++i) {  // 20 Hz, from before the first cloud to after the last
      const double t = 99.95 + 0.05 * i;
      tf2_msgs::TFMessage tf;
      tf.transforms.push_back(Transform("odom", "base_link", t, BaseAt(t)));
      bag.write("/tf", Stamp(t), tf);
      nav_msgs::Odometry odom;
      odom.header.stamp = Stamp(t);
      odom.header.frame_id = "odom";
      odom.child_frame_id = "base_link";
      const geometry_msgs::TransformStamped pose = Transform("odom", "base_link", t, BaseAt(t));
      odom.pose.pose.position.x = pose.transform.translation.x;
      odom.pose.pose.position.y = pose.transform.translation.y;
      odom.pose.pose.position.z = pose.transform.translation.z;
      odom.pose.pose.orientation = pose.transform.rotation;
      bag.write("/odom", Stamp(t), odom);
    }
    for (int f = 0; f < kClouds; ++f) {
      const sensor_msgs::PointCloud2 velodyne = Cloud(f, false), ouster = Cloud(f, true);
      bag.write("/velodyne_points", velodyne.header.stamp, velodyne);
      bag.write("/ouster/points", ouster.header.stamp, ouster);
    }
  }
  fs::path bag_;
};

TEST_F(RosbagDriveTest, ATopicIsADriveInAnyLayoutAndByteOrder) {
  DriveOptions options;
  absl::StatusOr<RecordedDrive> drive = OpenRosbagDrive(bag_, options);
  ASSERT_FALSE(drive.ok());  // two cloud topics: which one?
  EXPECT_NE(drive.status().message().find("/ouster/points, /velodyne_points"), std::string::npos)
      << drive.status();
  for (const char* topic : {"/velodyne_points", "/ouster/points"}) {
    options.topic = topic;
    drive = OpenRosbagDrive(bag_, options);
    ASSERT_TRUE(drive.ok()) << drive.status();
    ASSERT_EQ(drive->num_frames(), kClouds);
    EXPECT_FALSE(drive->has_poses());
    ASSERT_TRUE(drive->has_timestamps());
    for (int f = 0; f < kClouds; ++f) {
      EXPECT_EQ(drive->timestamps_us()[f], 100'000'000 + 100'000 * f) << topic;
      absl::StatusOr<PointCloud> scan = drive->Scan(f);
      ASSERT_TRUE(scan.ok()) << scan.status();
      ASSERT_EQ(scan->size(), 4u);
      ASSERT_TRUE(scan->has_intensity());
      for (int k = 0; k < 4; ++k) {
        EXPECT_EQ(scan->points[k], Eigen::Vector3f(k + 1 + f, k, -1)) << topic << " " << f;
        EXPECT_EQ(scan->intensity[k], 10.0f * k);
      }
    }
  }
  options.topic = "/nope";
  drive = OpenRosbagDrive(bag_, options);
  ASSERT_FALSE(drive.ok());
  EXPECT_NE(drive.status().message().find("no sensor_msgs/PointCloud2 topic '/nope'"),
            std::string::npos);
}

TEST_F(RosbagDriveTest, PosesFromTfOrOdometryAreTheSensorsAtEachStamp) {
  for (const char* pose_topic : {"/tf", "/odom"}) {
    DriveOptions options;
    options.topic = "/velodyne_points";
    options.pose_topic = pose_topic;
    absl::StatusOr<RecordedDrive> drive = OpenRosbagDrive(bag_, options);
    ASSERT_TRUE(drive.ok()) << pose_topic << ": " << drive.status();
    ASSERT_TRUE(drive->has_poses());
    for (int f = 0; f < kClouds; ++f) {
      // Stamps 100.0, 100.1, ... fall on /tf samples; the rotation rate is constant, so the
      // interpolated pose is exact too.
      const Pose want = BaseAt(100.0 + 0.1 * f) * Mount();
      EXPECT_TRUE(drive->poses()[f].isApprox(want, 1e-9)) << pose_topic << " " << f << "\n"
                                                          << drive->poses()[f].matrix() << "\n"
                                                          << want.matrix();
    }
  }
  DriveOptions options;
  options.topic = "/ouster/points";  // os_sensor has no transform to odom
  options.pose_topic = "/tf";
  absl::StatusOr<RecordedDrive> drive = OpenRosbagDrive(bag_, options);
  ASSERT_FALSE(drive.ok());
  EXPECT_NE(drive.status().message().find("'os_sensor' has no transform"), std::string::npos)
      << drive.status();
  options.fixed_frame = "odom";
  drive = OpenRosbagDrive(bag_, options);
  ASSERT_FALSE(drive.ok());
  EXPECT_NE(drive.status().message().find("not connected"), std::string::npos) << drive.status();
  options.fixed_frame.clear();
  options.topic = "/velodyne_points";
  options.pose_topic = "/velodyne_points";
  drive = OpenRosbagDrive(bag_, options);
  ASSERT_FALSE(drive.ok());
  EXPECT_NE(drive.status().message().find("not nav_msgs/Odometry"), std::string::npos);
  options.pose_topic = "/gps";
  EXPECT_FALSE(OpenRosbagDrive(bag_, options).ok());
  options.pose_topic = "/tf";
  options.fixed_frame = "map";
  drive = OpenRosbagDrive(bag_, options);
  ASSERT_FALSE(drive.ok());
  EXPECT_NE(drive.status().message().find("cloud 0"), std::string::npos) << drive.status();
}

TEST_F(RosbagDriveTest, MalformedBagsAndCloudsAreRefusedWithTheirPlace) {
  const std::string bytes = *ReadFileBytes(bag_);
  const fs::path cut = dir() / "cut.bag";
  ASSERT_TRUE(WriteFileBytes(cut, bytes.substr(0, bytes.size() / 3)).ok());
  DriveOptions options;
  options.topic = "/velodyne_points";
  absl::StatusOr<RecordedDrive> drive = OpenRosbagDrive(cut, options);
  ASSERT_FALSE(drive.ok());
  EXPECT_NE(drive.status().message().find(cut.string()), std::string::npos) << drive.status();
  const fs::path text = dir() / "text.bag";
  ASSERT_TRUE(WriteFileBytes(text, "not a bag").ok());
  EXPECT_FALSE(OpenRosbagDrive(text, options).ok());

  // A cloud whose data is shorter than its rows: refused when read, naming cloud and stamp.
  const fs::path short_data = dir() / "short.bag";
  {
    rosbag::Bag bag(short_data.string(), rosbag::bagmode::Write);
    sensor_msgs::PointCloud2 good = Cloud(0, false), bad = Cloud(1, false);
    bad.data.resize(bad.data.size() - 3);
    bag.write("/velodyne_points", good.header.stamp, good);
    bag.write("/velodyne_points", bad.header.stamp, bad);
  }
  drive = OpenRosbagDrive(short_data, options);
  ASSERT_TRUE(drive.ok()) << drive.status();
  EXPECT_TRUE(drive->Scan(0).ok());
  const absl::StatusOr<PointCloud> scan = drive->Scan(1);
  ASSERT_FALSE(scan.ok());
  EXPECT_NE(scan.status().message().find("short.bag: cloud 1 on '/velodyne_points' (stamp 100."),
            std::string::npos)
      << scan.status();
  EXPECT_NE(scan.status().message().find("data holds 85 bytes"), std::string::npos);
}

}  // namespace
}  // namespace lidarcast
