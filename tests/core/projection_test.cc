#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/io/kitti_io.h"
#include "synthetic_scan.h"
#include "test_paths.h"

namespace lidarcast {
namespace {

RangeProjector Hdl64() { return *RangeProjector::Create(*SensorPreset("hdl64e")); }

double Yaw(const Eigen::Vector3f& p) { return std::atan2(double(p.y()), double(p.x())); }
double Pitch(const Eigen::Vector3f& p) {
  return std::asin(double(p.z()) / p.cast<double>().norm());
}

double AngleDiff(double a, double b) {
  double d = std::fmod(a - b, 2.0 * M_PI);
  if (d > M_PI) d -= 2.0 * M_PI;
  if (d < -M_PI) d += 2.0 * M_PI;
  return std::abs(d);
}

// Every re-projected point lies within half a pixel of angle of its source point, at its range.
void ExpectRoundTrip(const RangeProjector& projector, const PointCloud& cloud) {
  const SensorConfig& s = projector.config();
  const RangeImage image = projector.Project(cloud);
  std::vector<int32_t> pixels;
  const PointCloud back = projector.Reproject(image.range, {}, {}, &pixels);
  ASSERT_EQ(back.size(), static_cast<size_t>(image.valid_count()));
  const double col_step = 2.0 * M_PI / s.width;
  const double row_step = s.fov_rad() / s.height;
  int checked = 0;
  for (size_t i = 0; i < back.size(); ++i) {
    const Eigen::Vector3f& src = cloud.points[image.index[pixels[i]]];
    const double pitch = Pitch(src);
    EXPECT_NEAR(back.points[i].norm(), src.norm(), 1e-4 * src.norm());
    EXPECT_LE(AngleDiff(Yaw(back.points[i]), Yaw(src)), 0.5 * col_step + 1e-6) << i;
    // Points outside the vertical field are clamped into the first or last row.
    if (pitch > s.fov_up_rad() || pitch < s.fov_down_rad()) continue;
    EXPECT_LE(std::abs(Pitch(back.points[i]) - pitch), 0.5 * row_step + 1e-6) << i;
    ++checked;
  }
  EXPECT_GT(checked, 0);
}

TEST(RangeProjector, RejectsInvalidConfig) {
  SensorConfig bad = *SensorPreset("hdl64e");
  bad.height = 0;
  EXPECT_FALSE(RangeProjector::Create(bad).ok());
}

TEST(RangeProjector, PixelCentresProjectToTheirOwnPixel) {
  const RangeProjector p = Hdl64();
  for (int row = 0; row < p.height(); row += 7) {
    for (int col = 0; col < p.width(); col += 13) {
      const Eigen::Vector3f point = p.PixelDirection(row, col, PixelAnchor::kCenter) * 20.0f;
      const PixelCoord px = p.PixelOf(point);
      ASSERT_EQ(px.row, row);
      ASSERT_EQ(px.col, col);
    }
  }
}

TEST(RangeProjector, MatchesReferenceFormulaForEveryPoint) {
  // The fast path must give the pixel of the exact formula, also for points on pixel borders.
  const RangeProjector p = Hdl64();
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> coord(-60.0f, 60.0f);
  PointCloud cloud;
  for (int i = 0; i < 200000; ++i) {
    cloud.points.emplace_back(coord(rng), coord(rng), coord(rng) * 0.2f);
  }
  for (int row = 0; row < p.height(); ++row) {
    for (int col = 0; col < p.width(); col += 3) {
      cloud.points.push_back(p.PixelDirection(row, col, PixelAnchor::kCorner) * 15.0f);
    }
  }
  // Split the points into rounds in which no two share a pixel, then every point must own the
  // pixel the exact formula names.
  std::vector<int> uses(p.height() * p.width(), 0);
  std::vector<std::vector<int>> rounds;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const PixelCoord px = p.PixelOf(cloud.points[i]);
    const int round = uses[px.row * p.width() + px.col]++;
    if (round >= static_cast<int>(rounds.size())) rounds.resize(round + 1);
    rounds[round].push_back(static_cast<int>(i));
  }
  RangeImage image;
  for (const std::vector<int>& members : rounds) {
    PointCloud part;
    for (int i : members) part.points.push_back(cloud.points[i]);
    p.ProjectInto(part, &image, {false});
    for (size_t j = 0; j < members.size(); ++j) {
      const PixelCoord px = p.PixelOf(part.points[j]);
      ASSERT_EQ(image.index[px.row * p.width() + px.col], static_cast<int32_t>(j))
          << "point " << members[j];
    }
  }
}

TEST(RangeProjector, ClosestPointWinsAPixel) {
  const RangeProjector p = Hdl64();
  const Eigen::Vector3f dir = p.PixelDirection(10, 100, PixelAnchor::kCenter);
  PointCloud cloud;
  cloud.points = {dir * 30.0f, dir * 5.0f, dir * 12.0f, dir * 5.0f};
  cloud.intensity = {0.1f, 0.2f, 0.3f, 0.4f};
  ProjectionStats stats;
  const RangeImage image = p.Project(cloud, {}, &stats);
  const int px = image.pixel(10, 100);
  EXPECT_FLOAT_EQ(image.range[px], 5.0f);
  EXPECT_EQ(image.index[px], 1);  // equal ranges: the first point stays
  EXPECT_FLOAT_EQ(image.intensity[px], 0.2f);
  EXPECT_FLOAT_EQ(image.xyz[3 * px], cloud.points[1].x());
  EXPECT_EQ(image.valid_count(), 1);
  EXPECT_EQ(stats.occluded, 3);
  EXPECT_EQ(stats.pixels_filled, 1);
}

TEST(RangeProjector, EmptyPixelsHoldMinusOne) {
  const RangeProjector p = Hdl64();
  const RangeImage image = p.Project(PointCloud{});
  ASSERT_EQ(image.range.size(), 64u * 2048u);
  for (size_t i = 0; i < image.range.size(); ++i) {
    ASSERT_EQ(image.range[i], -1.0f);
    ASSERT_EQ(image.index[i], -1);
    ASSERT_EQ(image.intensity[i], -1.0f);
  }
}

TEST(RangeProjector, PointsOutsideTheVerticalFieldLandInTheFirstOrLastRow) {
  const RangeProjector p = Hdl64();
  PointCloud cloud;
  cloud.points = {{10.0f, 3.0f, 8.0f}, {10.0f, 0.0f, -9.0f}, {0.0f, 0.0f, 5.0f}};
  const RangeImage image = p.Project(cloud);
  EXPECT_EQ(p.PixelOf(cloud.points[0]).row, 0);
  EXPECT_EQ(p.PixelOf(cloud.points[1]).row, p.height() - 1);
  EXPECT_EQ(p.PixelOf(cloud.points[2]).row, 0);  // straight up
  EXPECT_EQ(image.valid_count(), 3);
}

TEST(RangeProjector, PointsOutsideTheFieldCanBeDroppedInstead) {
  const RangeProjector p = Hdl64();
  PointCloud cloud;
  cloud.points = {{10.0f, 3.0f, 8.0f}, {10.0f, 0.0f, -9.0f}, {10.0f, 0.0f, -1.0f}};
  ProjectionOptions options;
  options.drop_outside_fov = true;
  ProjectionStats stats;
  EXPECT_EQ(p.Project(cloud, options, &stats).valid_count(), 1);
  EXPECT_EQ(stats.dropped_fov, 2);
  EXPECT_EQ(stats.occluded, 0);
}

TEST(RangeProjector, ColumnsFollowTheReferenceYaw) {
  const RangeProjector p = Hdl64();
  // yaw = -atan2(y, x): straight ahead is the middle column, left (+y) lies left of it.
  EXPECT_EQ(p.PixelOf({10.0f, 0.0f, 0.0f}).col, p.width() / 2);
  EXPECT_LT(p.PixelOf({10.0f, 1.0f, 0.0f}).col, p.width() / 2);
  EXPECT_GT(p.PixelOf({10.0f, -1.0f, 0.0f}).col, p.width() / 2);
  EXPECT_EQ(p.PixelOf({-10.0f, 0.0f, 0.0f}).col, 0);               // atan2(+0, -x) = pi
  EXPECT_EQ(p.PixelOf({-10.0f, -0.0f, 0.0f}).col, p.width() - 1);  // -pi, clamped
}

TEST(RangeProjector, DropsNonFiniteAndOriginPoints) {
  const RangeProjector p = Hdl64();
  const float inf = std::numeric_limits<float>::infinity();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  PointCloud cloud;
  cloud.points = {{nan, 1, 1}, {1, inf, 1}, {1, 1, -inf}, {0, 0, 0}, {5, 5, 0}};
  ProjectionStats stats;
  const RangeImage image = p.Project(cloud, {}, &stats);
  EXPECT_EQ(stats.dropped_invalid, 4);
  EXPECT_EQ(image.valid_count(), 1);
  for (float r : image.range) ASSERT_TRUE(std::isfinite(r));
}

TEST(RangeProjector, RangeFilterIsOptional) {
  const RangeProjector p = Hdl64();
  PointCloud cloud;
  cloud.points = {{0.5f, 0, 0}, {100.0f, 0, 1}, {20.0f, 3, 0}};
  EXPECT_EQ(p.Project(cloud).valid_count(), 3);
  ProjectionStats stats;
  ProjectionOptions options;
  options.filter_range = true;
  EXPECT_EQ(p.Project(cloud, options, &stats).valid_count(), 1);
  EXPECT_EQ(stats.dropped_range, 2);
}

TEST(RangeProjector, RoundTripOnSyntheticScans) {
  for (const std::string& name : SensorPresetNames()) {
    SCOPED_TRACE(name);
    const SensorConfig sensor = *SensorPreset(name);
    const RangeProjector p = *RangeProjector::Create(sensor);
    testing::SyntheticScanOptions options;
    options.azimuth_steps = sensor.width;
    ExpectRoundTrip(p, testing::SyntheticScan(sensor, options));
  }
}

TEST(RangeProjector, RoundTripOnRandomPointsWithCollisions) {
  const RangeProjector p = Hdl64();
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> coord(-40.0f, 40.0f);
  PointCloud cloud;
  for (int i = 0; i < 300000; ++i)
    cloud.points.emplace_back(coord(rng), coord(rng), coord(rng) * 0.3f);
  ProjectionStats stats;
  p.Project(cloud, {}, &stats);
  EXPECT_GT(stats.occluded, 0);
  ExpectRoundTrip(p, cloud);
}

TEST(RangeProjector, MovedRangesEqualTheMergedCloudsProjection) {
  const RangeProjector p = Hdl64();
  testing::SyntheticScanOptions scan;
  scan.azimuth_steps = 900;
  std::vector<PointCloud> clouds;
  std::vector<Eigen::Isometry3f> transforms;
  for (int c = 0; c < 3; ++c) {
    scan.seed = 20 + c;
    clouds.push_back(testing::SyntheticScan(*SensorPreset("hdl64e"), scan));
    Eigen::Isometry3f t = Eigen::Isometry3f::Identity();
    t.rotate(Eigen::AngleAxisf(0.03f * static_cast<float>(c), Eigen::Vector3f::UnitZ()));
    t.translation() << 0.9f * static_cast<float>(c), 0.1f, -0.05f * static_cast<float>(c);
    transforms.push_back(t);
  }
  // Points on pixel borders, out of range, beyond the field, non-finite and at the origin.
  clouds[1].points.emplace_back(0.0f, 0.0f, 0.0f);
  clouds[1].points.emplace_back(std::numeric_limits<float>::quiet_NaN(), 1.0f, 1.0f);
  clouds[1].points.emplace_back(200.0f, 0.0f, 0.0f);
  clouds[1].points.emplace_back(10.0f, 0.0f, 9.0f);
  clouds[1].points.emplace_back(10.0f, 0.0f, -9.0f);
  for (int i = 0; i < 64; ++i)
    clouds[2].points.push_back(p.PixelDirection(i, 7, PixelAnchor::kCorner) * 12.0f);
  std::vector<const PointCloud*> pointers;
  PointCloud merged;
  for (size_t c = 0; c < clouds.size(); ++c) {
    pointers.push_back(&clouds[c]);
    for (const Eigen::Vector3f& q : clouds[c].points) merged.points.push_back(transforms[c] * q);
  }
  for (const bool drop : {false, true}) {
    for (const bool filter : {false, true}) {
      ProjectionOptions options;
      options.with_attributes = false;
      options.drop_outside_fov = drop;
      options.filter_range = filter;
      const std::vector<float> expected = p.Project(merged, options).range;
      const std::vector<float> ranges = p.ProjectMovedRanges(pointers, transforms, options);
      ASSERT_EQ(ranges.size(), expected.size());
      int filled = 0;
      for (size_t i = 0; i < ranges.size(); ++i) {
        // Bit for bit: the same pixel, the same float.
        ASSERT_EQ(std::memcmp(&ranges[i], &expected[i], sizeof(float)), 0)
            << "pixel " << i << ": " << ranges[i] << " vs " << expected[i];
        filled += ranges[i] > 0 ? 1 : 0;
      }
      EXPECT_GT(filled, 50000);
    }
  }
}

TEST(RangeProjector, CornerAnchorMatchesTheReferenceReprojection) {
  const RangeProjector p = Hdl64();
  const SensorConfig& s = p.config();
  const Eigen::Vector3f d = p.PixelDirection(5, 300, PixelAnchor::kCorner);
  const double yaw = M_PI * (1.0 - 2.0 * 300 / s.width);
  const double pitch = (1.0 - 5.0 / s.height) * s.fov_rad() + s.fov_down_rad();
  EXPECT_NEAR(Yaw(d), yaw, 1e-6);
  EXPECT_NEAR(Pitch(d), pitch, 1e-6);
}

TEST(RangeProjector, ReprojectAppliesTheMask) {
  const RangeProjector p = Hdl64();
  std::vector<float> range(p.height() * p.width(), 10.0f);
  std::vector<float> mask(range.size(), 0.2f);
  mask[5] = 0.5f;
  mask[77] = 0.9f;
  range[77] = -1.0f;  // invalid range is dropped even with a high mask
  const PointCloud cloud = p.Reproject(range, mask);
  ASSERT_EQ(cloud.size(), 1u);
  EXPECT_NEAR(cloud.points[0].norm(), 10.0f, 1e-4);
}

TEST(RangeProjector, RoundTripOnRealKittiFrames) {
  const std::filesystem::path dir = testing::RealKittiFramesDir();
  if (dir.empty()) GTEST_SKIP() << "../shared/data/kitti_object_velodyne is not here";
  const RangeProjector p = Hdl64();
  for (const char* name : {"000000.bin", "000001.bin"}) {
    SCOPED_TRACE(name);
    absl::StatusOr<PointCloud> cloud = ReadKittiScan(dir / name);
    ASSERT_TRUE(cloud.ok()) << cloud.status();
    ASSERT_GT(cloud->size(), 15000u);
    ExpectRoundTrip(p, *cloud);
    const RangeImage image = p.Project(*cloud);
    EXPECT_GT(image.valid_count(), 10000);
  }
}

}  // namespace
}  // namespace lidarcast
