// A sensor's geometry fitted from its own scans: simulated drives of every preset give the
// preset back; real HDL-64E scans give a geometry close to the hdl64e preset.
#include "lidarcast/geometry/sensor_fit.h"

#include <gtest/gtest.h>

#include "lidarcast/io/kitti_io.h"
#include "lidarcast/io/kitti_sequence.h"
#include "lidarcast/sim/sequence_simulation.h"
#include "test_paths.h"

namespace lidarcast {
namespace {

class SensorFitTest : public testing::TempDirTest {
 protected:
  std::vector<PointCloud> Simulate(const SensorConfig& sensor, int frames) {
    sim::SimulationConfig c;
    c.town = *sim::TownPreset("town");
    c.sensor = sensor;
    c.lidar = sim::DefaultLidarModel(sensor);
    c.frames = frames;
    c.seed = 21;
    const auto out = dir() / sensor.name;
    EXPECT_TRUE(sim::SimulateSequence(c, out).ok());
    const KittiSequence seq = *KittiSequence::Open(out);
    std::vector<PointCloud> scans;
    for (int f = 0; f < frames; ++f) scans.push_back(*seq.Scan(f));
    return scans;
  }
};

TEST_F(SensorFitTest, SimulatedScansOfEveryPresetGiveThePresetBack) {
  for (const std::string& name : SensorPresetNames()) {
    if (name == "hdl64e" || name == "apollo") continue;  // KITTI's uneven beams: the next test
    SCOPED_TRACE(name);
    const SensorConfig preset = *SensorPreset(name);
    absl::StatusOr<FittedSensor> fit = FitSensor(Simulate(preset, 3), name);
    ASSERT_TRUE(fit.ok()) << fit.status();
    std::printf("%s: %d x %d, %.2f to %.2f deg, %.1f-%.0f m, mounted %.2f m, rows off by %.3f\n",
                name.c_str(), fit->config.height, fit->config.width, fit->config.fov_down_deg,
                fit->config.fov_up_deg, fit->config.min_range_m, fit->config.max_range_m,
                fit->mount_height_m, fit->mean_row_offset);
    EXPECT_EQ(fit->config.height, preset.height);
    EXPECT_EQ(fit->config.width, preset.width);
    EXPECT_NEAR(fit->config.fov_up_deg, preset.fov_up_deg, 0.1);
    EXPECT_NEAR(fit->config.fov_down_deg, preset.fov_down_deg, 0.1);
    EXPECT_LE(fit->config.max_range_m, preset.max_range_m + 1.0);  // what the town let it see
    EXPECT_LT(fit->mean_row_offset, 0.05);
    EXPECT_NEAR(fit->mount_height_m, 1.73, 0.1);
  }
}

TEST_F(SensorFitTest, SimulatedHdl64eScansComeCloseToThePreset) {
  const SensorConfig preset = *SensorPreset("hdl64e");
  absl::StatusOr<FittedSensor> fit = FitSensor(Simulate(preset, 3));
  ASSERT_TRUE(fit.ok()) << fit.status();
  EXPECT_EQ(fit->config.height, 64);
  EXPECT_EQ(fit->config.width, 2048);
  EXPECT_NEAR(fit->config.fov_up_deg, preset.fov_up_deg, 0.5);
  EXPECT_NEAR(fit->config.fov_down_deg, preset.fov_down_deg, 1.5);
}

TEST(SensorFit, RealHdl64eScansComeCloseToThePreset) {
  const std::filesystem::path dir = std::filesystem::path(LIDARCAST_SOURCE_DIR) / ".." / "shared" /
                                    "data" / "kitti_odometry_00_0-50" / "sequences" / "00" /
                                    "velodyne";
  if (!std::filesystem::is_directory(dir)) GTEST_SKIP() << dir << " is not here";
  std::vector<PointCloud> scans;
  for (int f = 0; f < 10; ++f) {
    char file[16];
    std::snprintf(file, sizeof file, "%06d.bin", f * 5);
    scans.push_back(*ReadKittiScan(dir / file));
  }
  absl::StatusOr<FittedSensor> fit = FitSensor(scans);
  ASSERT_TRUE(fit.ok()) << fit.status();
  std::printf(
      "real: %d x %d, %.2f to %.2f deg, %.1f-%.0f m, mounted %.2f m, rows off by %.3f "
      "(max %.2f), %.4f deg a step\n",
      fit->config.height, fit->config.width, fit->config.fov_down_deg, fit->config.fov_up_deg,
      fit->config.min_range_m, fit->config.max_range_m, fit->mount_height_m, fit->mean_row_offset,
      fit->max_row_offset, fit->azimuth_step_deg);
  EXPECT_NEAR(fit->config.height, 64, 4);
  EXPECT_EQ(fit->config.width, 2048);
  EXPECT_NEAR(fit->config.fov_up_deg, 3.0, 1.0);
  EXPECT_NEAR(fit->config.fov_down_deg, -25.0, 2.0);
  EXPECT_NEAR(fit->mount_height_m, 1.73, 0.15);
}

TEST(SensorFit, TooFewPointsAreRefused) {
  EXPECT_FALSE(FitSensor({}).ok());
  PointCloud few;
  few.points.assign(10, Eigen::Vector3f(10, 0, 0));
  EXPECT_FALSE(FitSensor({few}).ok());
}

}  // namespace
}  // namespace lidarcast
