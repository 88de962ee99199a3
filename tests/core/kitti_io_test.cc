#include "lidarcast/io/kitti_io.h"

#include <gtest/gtest.h>

#include <fstream>

#include "lidarcast/io/kitti_sequence.h"
#include "test_paths.h"

namespace lidarcast {
namespace {

namespace fs = std::filesystem;

class KittiIoTest : public testing::TempDirTest {
 protected:
  void WriteText(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }
  static PointCloud ThreePoints() {
    PointCloud c;
    c.points = {{1, 2, 3}, {-4, 5.5f, -6}, {7, 8, 9}};
    c.intensity = {0.1f, 0.5f, 0.9f};
    return c;
  }
  // dataset/sequences/<id>/velodyne with `frames` scans.
  fs::path MakeSequence(const std::string& id, int frames) {
    const fs::path seq = dir() / "sequences" / id;
    fs::create_directories(seq / "velodyne");
    for (int i = 0; i < frames; ++i) {
      char name[16];
      std::snprintf(name, sizeof(name), "%06d.bin", i);
      EXPECT_TRUE(WriteKittiScan(seq / "velodyne" / name, ThreePoints()).ok());
    }
    return seq;
  }
};

TEST_F(KittiIoTest, ScanRoundTrip) {
  const fs::path path = dir() / "scan.bin";
  ASSERT_TRUE(WriteKittiScan(path, ThreePoints()).ok());
  EXPECT_EQ(fs::file_size(path), 48u);
  absl::StatusOr<PointCloud> back = ReadKittiScan(path);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->size(), 3u);
  EXPECT_EQ(back->points[1], Eigen::Vector3f(-4, 5.5f, -6));
  EXPECT_FLOAT_EQ(back->intensity[2], 0.9f);
}

TEST_F(KittiIoTest, ScanWithoutIntensityGetsZero) {
  PointCloud c = ThreePoints();
  c.intensity.clear();
  ASSERT_TRUE(WriteKittiScan(dir() / "a.bin", c).ok());
  EXPECT_EQ(ReadKittiScan(dir() / "a.bin")->intensity[0], 0.0f);
}

TEST_F(KittiIoTest, TruncatedScanIsReported) {
  const fs::path path = dir() / "cut.bin";
  ASSERT_TRUE(WriteKittiScan(path, ThreePoints()).ok());
  fs::resize_file(path, 40);
  absl::StatusOr<PointCloud> r = ReadKittiScan(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(r.status().message().find("cut.bin"), std::string::npos);
  EXPECT_NE(r.status().message().find("multiple of 16"), std::string::npos);
}

TEST_F(KittiIoTest, MissingScanIsNotFound) {
  EXPECT_EQ(ReadKittiScan(dir() / "none.bin").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(KittiIoTest, EmptyScanIsAnEmptyCloud) {
  WriteText(dir() / "empty.bin", "");
  absl::StatusOr<PointCloud> r = ReadKittiScan(dir() / "empty.bin");
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->empty());
}

TEST_F(KittiIoTest, PosesRoundTrip) {
  Pose a = Pose::Identity();
  Pose b = Pose::Identity();
  b.translate(Eigen::Vector3d(1.5, -2.25, 0.125));
  b.rotate(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  ASSERT_TRUE(WritePoses(dir() / "poses.txt", {a, b}).ok());
  absl::StatusOr<std::vector<Pose>> back = ReadPoses(dir() / "poses.txt");
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->size(), 2u);
  EXPECT_TRUE(back->at(1).matrix().isApprox(b.matrix(), 1e-12));
}

TEST_F(KittiIoTest, UnparsablePoseLineNamesFileAndLine) {
  WriteText(dir() / "poses.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n");
  absl::StatusOr<std::vector<Pose>> r = ReadPoses(dir() / "poses.txt");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("poses.txt:2"), std::string::npos) << r.status();
  WriteText(dir() / "poses.txt", "1 0 0 0 0 1 0 x 0 0 1 0\n");
  r = ReadPoses(dir() / "poses.txt");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("poses.txt:1: 'x'"), std::string::npos) << r.status();
}

TEST_F(KittiIoTest, TimesAndCalib) {
  ASSERT_TRUE(WriteTimes(dir() / "times.txt", {0.0, 0.1, 0.2}).ok());
  EXPECT_NEAR(ReadTimes(dir() / "times.txt")->at(2), 0.2, 1e-9);
  WriteText(dir() / "calib.txt",
            "P0: 1 0 0 0 0 1 0 0 0 0 1 0\nTr: 0 -1 0 0 0 0 -1 0 1 0 0 -0.27\n");
  absl::StatusOr<KittiCalib> calib = ReadCalib(dir() / "calib.txt");
  ASSERT_TRUE(calib.ok()) << calib.status();
  ASSERT_TRUE(calib->has_velo_to_cam());
  // Velodyne x (forward) is camera z.
  EXPECT_NEAR((calib->velo_to_cam().linear() * Eigen::Vector3d(1, 0, 0)).z(), 1.0, 1e-12);
  EXPECT_NEAR(calib->velo_to_cam().translation().z(), -0.27, 1e-12);
  WriteText(dir() / "calib.txt", "P0 1 0 0\n");
  EXPECT_NE(ReadCalib(dir() / "calib.txt").status().message().find("calib.txt:1"),
            std::string::npos);
}

TEST_F(KittiIoTest, CameraPosesBecomeLidarPoses) {
  KittiCalib calib;
  calib.matrices["Tr"] << 0, -1, 0, 0, 0, 0, -1, 0, 1, 0, 0, 0;
  Pose cam = Pose::Identity();
  cam.translation() = Eigen::Vector3d(0, 0, 2);  // camera moved 2 m along its z (forward)
  const std::vector<Pose> lidar = CameraPosesToLidar({cam}, calib);
  EXPECT_TRUE(lidar[0].translation().isApprox(Eigen::Vector3d(2, 0, 0), 1e-12));
}

TEST_F(KittiIoTest, SequenceOpensScansPosesAndTimes) {
  const fs::path seq = MakeSequence("04", 3);
  ASSERT_TRUE(WritePoses(seq / "poses.txt", std::vector<Pose>(3, Pose::Identity())).ok());
  ASSERT_TRUE(WriteTimes(seq / "times.txt", {0.0, 0.1, 0.2}).ok());
  absl::StatusOr<KittiSequence> s = KittiSequence::Open(dir(), "04");
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->id(), "04");
  EXPECT_EQ(s->num_frames(), 3);
  EXPECT_TRUE(s->has_poses());
  EXPECT_TRUE(s->has_times());
  EXPECT_EQ(s->Scan(2)->size(), 3u);
  EXPECT_EQ(s->Scan(3).status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(*ListSequences(dir()), std::vector<std::string>{"04"});
}

TEST_F(KittiIoTest, SequenceGivesLidarPosesWithAndWithoutCalib) {
  const fs::path seq = MakeSequence("05", 1);
  Pose cam = Pose::Identity();
  cam.translation() = Eigen::Vector3d(0, 0, 2);
  ASSERT_TRUE(WritePoses(seq / "poses.txt", {cam}).ok());
  EXPECT_TRUE(KittiSequence::Open(dir(), "05")->lidar_poses()[0].isApprox(cam));
  WriteText(seq / "calib.txt", "Tr: 0 -1 0 0 0 0 -1 0 1 0 0 0\n");
  const std::vector<Pose> lidar = KittiSequence::Open(dir(), "05")->lidar_poses();
  EXPECT_TRUE(lidar[0].translation().isApprox(Eigen::Vector3d(2, 0, 0), 1e-12));
}

TEST_F(KittiIoTest, SequenceReadsOfficialPosesFolder) {
  MakeSequence("07", 2);
  fs::create_directories(dir() / "poses");
  ASSERT_TRUE(WritePoses(dir() / "poses" / "07.txt", std::vector<Pose>(2, Pose::Identity())).ok());
  absl::StatusOr<KittiSequence> s = KittiSequence::Open(dir() / "sequences" / "07");
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_TRUE(s->has_poses());
}

TEST_F(KittiIoTest, SequenceErrorsNameWhatIsWrong) {
  absl::StatusOr<KittiSequence> missing = KittiSequence::Open(dir(), "09");
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  fs::create_directories(dir() / "sequences" / "10");
  absl::StatusOr<KittiSequence> no_velodyne = KittiSequence::Open(dir(), "10");
  EXPECT_NE(no_velodyne.status().message().find("velodyne"), std::string::npos);
  const fs::path seq = MakeSequence("05", 3);
  ASSERT_TRUE(WritePoses(seq / "poses.txt", std::vector<Pose>(2, Pose::Identity())).ok());
  absl::StatusOr<KittiSequence> mismatch = KittiSequence::Open(seq);
  ASSERT_FALSE(mismatch.ok());
  EXPECT_NE(mismatch.status().message().find("poses.txt"), std::string::npos);
  WriteText(seq / "poses.txt", "garbage\n");
  EXPECT_NE(KittiSequence::Open(seq).status().message().find("poses.txt:1"), std::string::npos);
}

TEST(SequenceList, ParsesRangesAndLists) {
  EXPECT_EQ(*ParseSequenceList("00-02,08"), (std::vector<std::string>{"00", "01", "02", "08"}));
  EXPECT_EQ(*ParseSequenceList("10"), std::vector<std::string>{"10"});
  EXPECT_FALSE(ParseSequenceList("").ok());
  EXPECT_FALSE(ParseSequenceList("05-02").ok());
  EXPECT_FALSE(ParseSequenceList("a-b").ok());
  EXPECT_FALSE(ParseSequenceList("1-2-3").ok());
}

TEST(RealKittiFrames, ReadWithExpectedSizes) {
  const fs::path dir = testing::RealKittiFramesDir();
  if (dir.empty()) GTEST_SKIP() << "../shared/data/kitti_object_velodyne is not here";
  absl::StatusOr<PointCloud> a = ReadKittiScan(dir / "000000.bin");
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->size(), fs::file_size(dir / "000000.bin") / 16);
  EXPECT_GT(a->size(), 19000u);
  EXPECT_LT(a->size(), 22000u);
}

}  // namespace
}  // namespace lidarcast
