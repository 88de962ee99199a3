#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "lidarcast/base/file_util.h"
#include "lidarcast/drive/recorded_drive.h"
#include "lidarcast/io/kitti_io.h"
#include "lidarcast/io/pcd.h"
#include "lidarcast/io/ply.h"
#include "test_paths.h"

namespace lidarcast {
namespace {

namespace fs = std::filesystem;

// Written by PCL (tests/data/drives/make_fixtures.sh): 240 points, one NaN, one at (0, 0, 0).
fs::path Fixture(const std::string& name) {
  return fs::path(LIDARCAST_SOURCE_DIR) / "tests/data/drives" / name;
}
const char* const kFixtures[] = {"velodyne_ascii.pcd", "velodyne_binary.pcd",
                                 "velodyne_binary_compressed.pcd", "velodyne_ascii.ply",
                                 "velodyne_binary.ply"};

absl::StatusOr<PointCloud> ReadAny(const fs::path& path) {
  return path.extension() == ".pcd" ? ReadPcd(path) : ReadPly(path);
}

class PointCloudFilesTest : public testing::TempDirTest {};

TEST_F(PointCloudFilesTest, EveryFormatPclWritesGivesTheSamePoints) {
  absl::StatusOr<PointCloud> ascii = ReadPcd(Fixture("velodyne_ascii.pcd"));
  ASSERT_TRUE(ascii.ok()) << ascii.status();
  ASSERT_EQ(ascii->size(), 238u);  // less the NaN and the no-return point
  ASSERT_TRUE(ascii->has_intensity());
  EXPECT_EQ(ascii->points[0], Eigen::Vector3f(5, 0, -1));
  EXPECT_EQ(ascii->intensity[9], 11.0f);  // the file's twelfth, after the two dropped
  EXPECT_NEAR(ascii->points[237].z(), -0.4f, 1e-6);
  for (const char* name : kFixtures) {
    absl::StatusOr<PointCloud> c = ReadAny(Fixture(name));
    ASSERT_TRUE(c.ok()) << name << ": " << c.status();
    ASSERT_EQ(c->size(), ascii->size()) << name;
    ASSERT_TRUE(c->has_intensity()) << name;
    for (size_t i = 0; i < c->size(); ++i) {
      ASSERT_LT((c->points[i] - ascii->points[i]).norm(), 1e-5) << name << " " << i;
      ASSERT_EQ(c->intensity[i], ascii->intensity[i]) << name << " " << i;
    }
  }
}

// Each malformed file is refused with its name and where reading stopped, never a crash.
TEST_F(PointCloudFilesTest, MalformedFilesAreRefusedWithFileAndOffset) {
  const auto refused = [&](const std::string& name, const std::string& bytes) {
    const fs::path path = dir() / name;
    EXPECT_TRUE(WriteFileBytes(path, bytes).ok());
    absl::StatusOr<PointCloud> c = ReadAny(path);
    EXPECT_FALSE(c.ok()) << name;
    EXPECT_NE(c.status().message().find(path.string()), std::string::npos) << c.status();
    return std::string(c.status().message());
  };
  for (const char* name : kFixtures) {
    const std::string bytes = *ReadFileBytes(Fixture(name));
    const std::string why = refused(std::string("cut_") + name, bytes.substr(0, bytes.size() / 2));
    EXPECT_NE(why.find("at byte"), std::string::npos) << why;
  }
  const std::string pcd = *ReadFileBytes(Fixture("velodyne_binary_compressed.pcd"));
  const size_t data = pcd.find("DATA binary_compressed\n") + 23;
  std::string corrupt = pcd;
  for (size_t i = data + 8; i < data + 40; ++i) corrupt[i] = static_cast<char>(0xFF);
  EXPECT_NE(refused("lzf.pcd", corrupt).find("does not decompress"), std::string::npos);
  std::string sizes = pcd;
  sizes[data + 4] = 1;  // uncompressed size
  EXPECT_NE(refused("sizes.pcd", sizes).find("uncompressed size"), std::string::npos);
  EXPECT_NE(refused("noxyz.pcd", "FIELDS a b\nSIZE 4 4\nTYPE F F\nPOINTS 0\nDATA binary\n")
                .find("no field 'x'"),
            std::string::npos);
  EXPECT_NE(refused("type.pcd", "FIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nPOINTS 1\nDATA ascii\n")
                .find("TYPE F with SIZE 3"),
            std::string::npos);
  EXPECT_NE(
      refused("mismatch.pcd", "FIELDS x y z\nSIZE 4 4\nTYPE F F F\nDATA ascii\n").find("SIZE 2"),
      std::string::npos);
  EXPECT_NE(refused("huge.pcd",
                    "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 99999999999\n"
                    "DATA binary\n")
                .find("is over"),
            std::string::npos);
  EXPECT_NE(refused("word.pcd",
                    "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n"
                    "1 2 three\n")
                .find("'three' is not a number"),
            std::string::npos);
  EXPECT_NE(refused("empty.pcd", "").find("no DATA line"), std::string::npos);
  EXPECT_NE(refused("notply.ply", "hello\n").find("not a PLY file"), std::string::npos);
  EXPECT_NE(refused("list.ply",
                    "ply\nformat ascii 1.0\nelement vertex 1\n"
                    "property list uchar float x\nend_header\n1 2\n")
                .find("is a list"),
            std::string::npos);
  EXPECT_NE(refused("noend.ply", "ply\nformat ascii 1.0\nelement vertex 1\n").find("end_header"),
            std::string::npos);
}

TEST_F(PointCloudFilesTest, AFolderOfFilesIsADriveWithStampsFromNamesAndPoses) {
  const fs::path folder = dir() / "drive";
  fs::create_directories(folder);
  std::vector<Pose> poses;
  for (int i = 0; i < 3; ++i) {
    fs::copy_file(Fixture("velodyne_binary_compressed.pcd"),
                  folder / ("1317022451.1" + std::to_string(i) + "0000.pcd"));
    Pose p = Pose::Identity();
    p.translation().x() = i;
    poses.push_back(p);
  }
  absl::StatusOr<RecordedDrive> drive = OpenRecordedDrive(folder);
  ASSERT_TRUE(drive.ok()) << drive.status();
  EXPECT_EQ(drive->num_frames(), 3);
  EXPECT_FALSE(drive->has_poses());
  ASSERT_TRUE(drive->has_timestamps());
  EXPECT_EQ(drive->timestamps_us(),
            (std::vector<int64_t>{1317022451100000, 1317022451110000, 1317022451120000}));
  absl::StatusOr<PointCloud> scan = drive->Scan(2);
  ASSERT_TRUE(scan.ok()) << scan.status();
  EXPECT_EQ(scan->size(), 238u);
  EXPECT_FALSE(drive->Scan(3).ok());

  ASSERT_TRUE(WritePoses(folder / "poses.txt", poses).ok());
  drive = OpenRecordedDrive(folder);
  ASSERT_TRUE(drive.ok()) << drive.status();
  ASSERT_TRUE(drive->has_poses());
  EXPECT_EQ(drive->poses()[2].translation().x(), 2.0);
  poses.pop_back();
  ASSERT_TRUE(WritePoses(folder / "poses.txt", poses).ok());
  EXPECT_FALSE(OpenRecordedDrive(folder).ok());  // 2 poses for 3 files
  fs::remove(folder / "poses.txt");

  fs::copy_file(Fixture("velodyne_binary.ply"), folder / "x.ply");
  drive = OpenRecordedDrive(folder);
  ASSERT_FALSE(drive.ok());
  EXPECT_NE(drive.status().message().find("both .pcd and .ply"), std::string::npos);
  EXPECT_FALSE(OpenRecordedDrive(dir() / "nothing_here").ok());
  fs::create_directories(dir() / "empty");
  EXPECT_FALSE(OpenRecordedDrive(dir() / "empty").ok());
}

TEST_F(PointCloudFilesTest, AKittiSequenceIsADriveWithItsPosesAndTimes) {
  const fs::path seq = dir() / "sequences" / "00";
  fs::create_directories(seq / "velodyne");
  PointCloud c;
  c.points = {{1, 2, 3}};
  c.intensity = {0.5f};
  std::vector<Pose> poses(2, Pose::Identity());
  for (int i = 0; i < 2; ++i) {
    ASSERT_TRUE(WriteKittiScan(seq / "velodyne" / ("00000" + std::to_string(i) + ".bin"), c).ok());
  }
  ASSERT_TRUE(WritePoses(seq / "poses.txt", poses).ok());
  ASSERT_TRUE(WriteTimes(seq / "times.txt", {0.0, 0.1}).ok());
  absl::StatusOr<RecordedDrive> drive = OpenRecordedDrive(seq);
  ASSERT_TRUE(drive.ok()) << drive.status();
  EXPECT_EQ(drive->num_frames(), 2);
  EXPECT_TRUE(drive->has_poses());
  EXPECT_EQ(drive->timestamps_us(), (std::vector<int64_t>{0, 100000}));
  EXPECT_EQ(drive->Scan(1)->points[0], Eigen::Vector3f(1, 2, 3));
}

}  // namespace
}  // namespace lidarcast
