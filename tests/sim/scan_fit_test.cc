// Scans against a sensor's geometry: real HDL-64E scans fit the hdl64e preset; simulated scans of
// other sensors do not.
#include "lidarcast/geometry/scan_fit.h"

#include <gtest/gtest.h>

#include <cmath>

#include "lidarcast/io/kitti_io.h"
#include "lidarcast/io/kitti_sequence.h"
#include "lidarcast/sim/sequence_simulation.h"
#include "test_paths.h"

namespace lidarcast {
namespace {

TEST(ScanFit, CountsPointsAboveBelowAndBeyondTheSensor) {
  SensorConfig sensor = *SensorPreset("hdl64e");  // +3 to -25 deg, up to 85 m
  PointCloud cloud;
  const auto at = [&](double elevation_deg, double range) {
    const double e = elevation_deg * M_PI / 180.0;
    cloud.points.emplace_back(static_cast<float>(range * std::cos(e)), 0.0f,
                              static_cast<float>(range * std::sin(e)));
  };
  at(0, 10);                                    // inside
  at(3.5, 10);                                  // above the edge, within the 1 degree tolerance
  at(5, 10);                                    // above
  at(-27, 10);                                  // below
  at(-10, 90);                                  // beyond the range
  cloud.points.emplace_back(0.0f, 0.0f, 0.0f);  // at the origin: not a point
  cloud.points.emplace_back(NAN, 0.0f, 1.0f);
  const ScanFit fit = MeasureScanFit(cloud, sensor);
  EXPECT_EQ(fit.points, 5);
  EXPECT_EQ(fit.outside_fov, 2);
  EXPECT_EQ(fit.beyond_range, 1);
  EXPECT_DOUBLE_EQ(fit.OutsideFovShare(), 0.4);
  EXPECT_DOUBLE_EQ(fit.BeyondRangeShare(), 0.2);
  EXPECT_EQ(MeasureScanFit(PointCloud{}, sensor).OutsideFovShare(), 0.0);
}

TEST(ScanFit, RealHdl64eScansFitTheirPreset) {
  const std::filesystem::path dir = std::filesystem::path(LIDARCAST_SOURCE_DIR) / ".." / "shared" /
                                    "data" / "kitti_odometry_00_0-50" / "sequences" / "00" /
                                    "velodyne";
  if (!std::filesystem::is_directory(dir)) GTEST_SKIP() << dir << " is not here";
  const SensorConfig sensor = *SensorPreset("hdl64e");
  int scans = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".bin" || ++scans > 10) continue;
    SCOPED_TRACE(entry.path().filename().string());
    const PointCloud cloud = *ReadKittiScan(entry.path());
    const ScanFit fit = MeasureScanFit(cloud, sensor);
    std::printf(
        "%s: %lld points (%.2f per pixel), %.4f outside the field of view, %.4f beyond "
        "85 m\n",
        entry.path().filename().c_str(), static_cast<long long>(fit.points),
        static_cast<double>(fit.points) / sensor.pixel_count(), fit.OutsideFovShare(),
        fit.BeyondRangeShare());
    EXPECT_LT(fit.OutsideFovShare(), 0.01);
    EXPECT_LT(fit.BeyondRangeShare(), 0.05);
    EXPECT_LT(static_cast<double>(fit.points) / sensor.pixel_count(), 1.0);
  }
}

class OtherSensorTest : public testing::TempDirTest {};

TEST_F(OtherSensorTest, SimulatedScansOfOtherSensorsDoNotFitTheHdl64e) {
  const SensorConfig hdl64e = *SensorPreset("hdl64e");
  for (const char* preset : {"vlp16", "vlp32c", "os1-128"}) {
    SCOPED_TRACE(preset);
    sim::SimulationConfig c;
    c.town = *sim::TownPreset("town");
    c.sensor = *SensorPreset(preset);
    c.lidar = sim::DefaultLidarModel(c.sensor);
    c.frames = 1;
    c.seed = 11;
    const auto out = dir() / preset;
    ASSERT_TRUE(sim::SimulateSequence(c, out).ok());
    const PointCloud cloud = *KittiSequence::Open(out)->Scan(0);
    const ScanFit own = MeasureScanFit(cloud, c.sensor);
    const ScanFit fit = MeasureScanFit(cloud, hdl64e);
    std::printf(
        "%s: %lld points, %.3f outside the hdl64e's field of view (own %.3f), %.3f beyond "
        "85 m\n",
        preset, static_cast<long long>(fit.points), fit.OutsideFovShare(), own.OutsideFovShare(),
        fit.BeyondRangeShare());
    EXPECT_LT(own.OutsideFovShare(), 0.01);
    EXPECT_GT(fit.OutsideFovShare(), 0.05);
  }
}

}  // namespace
}  // namespace lidarcast
