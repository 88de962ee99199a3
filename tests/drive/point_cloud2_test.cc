#include "lidarcast/io/point_cloud2.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "lidarcast/io/scalar_field.h"

namespace lidarcast {
namespace {

// Writes value as type at bytes, in the byte order asked.
void Put(double value, ScalarType type, bool big_endian, uint8_t* bytes) {
  StoreScalar(value, type, bytes);
  if (big_endian) std::reverse(bytes, bytes + ScalarSize(type));
}

// An Ouster-like layout: fields out of order, a ring and a time, 40-byte points, rows padded.
struct Cloud {
  PointCloud2Layout layout;
  std::vector<uint8_t> data;
};
Cloud OusterLike(bool big_endian) {
  Cloud c;
  c.layout.height = 2;
  c.layout.width = 3;
  c.layout.is_bigendian = big_endian;
  c.layout.point_step = 40;
  c.layout.row_step = 3 * 40 + 8;
  c.layout.fields = {{"intensity", 0, 7, 1}, {"ring", 4, 4, 1}, {"z", 8, 7, 1},
                     {"y", 12, 7, 1},        {"x", 16, 7, 1},   {"time", 24, 8, 1}};
  c.data.assign(c.layout.row_step * c.layout.height, 0xAB);
  for (uint32_t r = 0; r < 2; ++r) {
    for (uint32_t k = 0; k < 3; ++k) {
      uint8_t* p = c.data.data() + r * c.layout.row_step + k * c.layout.point_step;
      const double i = r * 3 + k;
      Put(10 * i, ScalarType::kFloat32, big_endian, p);
      Put(r, ScalarType::kUint16, big_endian, p + 4);
      Put(-i, ScalarType::kFloat32, big_endian, p + 8);
      Put(0.5 * i, ScalarType::kFloat32, big_endian, p + 12);
      Put(i + 1, ScalarType::kFloat32, big_endian, p + 16);
      Put(1e-3 * i, ScalarType::kFloat64, big_endian, p + 24);
    }
  }
  return c;
}

TEST(PointCloud2Test, FieldsAreFoundByNameInAnyOrderAndByteOrder) {
  for (bool big_endian : {false, true}) {
    const Cloud c = OusterLike(big_endian);
    absl::StatusOr<PointCloud> cloud = DecodePointCloud2(c.layout, c.data);
    ASSERT_TRUE(cloud.ok()) << cloud.status();
    ASSERT_EQ(cloud->size(), 6u);
    ASSERT_TRUE(cloud->has_intensity());
    for (int i = 0; i < 6; ++i) {
      EXPECT_EQ(cloud->points[i], Eigen::Vector3f(i + 1, 0.5f * i, -i)) << big_endian << " " << i;
      EXPECT_EQ(cloud->intensity[i], 10.0f * i);
    }
  }
}

TEST(PointCloud2Test, NoReturnAndNonFinitePointsAreDropped) {
  Cloud c = OusterLike(false);
  uint8_t* second = c.data.data() + c.layout.point_step;
  std::memset(second + 8, 0, 12);  // (0, 0, 0): no return
  const float nan = std::nanf("");
  std::memcpy(c.data.data() + c.layout.row_step + 16, &nan, 4);  // x of the fourth point
  absl::StatusOr<PointCloud> cloud = DecodePointCloud2(c.layout, c.data);
  ASSERT_TRUE(cloud.ok()) << cloud.status();
  EXPECT_EQ(cloud->size(), 4u);
}

TEST(PointCloud2Test, AnIntegerIntensityAndNoIntensity) {
  Cloud c = OusterLike(false);
  c.layout.fields[0].datatype = 2;  // uint8: the low byte of the float's bits
  ASSERT_TRUE(DecodePointCloud2(c.layout, c.data).ok());
  c.layout.fields.erase(c.layout.fields.begin());
  absl::StatusOr<PointCloud> cloud = DecodePointCloud2(c.layout, c.data);
  ASSERT_TRUE(cloud.ok());
  EXPECT_FALSE(cloud->has_intensity());
}

TEST(PointCloud2Test, BadLayoutsAreRefusedWithTheReason) {
  const auto refused = [](const Cloud& c) {
    absl::StatusOr<PointCloud> cloud = DecodePointCloud2(c.layout, c.data);
    EXPECT_FALSE(cloud.ok());
    return std::string(cloud.status().message());
  };
  Cloud c = OusterLike(false);
  c.layout.fields.erase(c.layout.fields.begin() + 4);
  EXPECT_NE(refused(c).find("no field 'x'"), std::string::npos) << refused(c);
  c = OusterLike(false);
  c.layout.fields[2].datatype = 9;
  EXPECT_NE(refused(c).find("datatype 9"), std::string::npos);
  c = OusterLike(false);
  c.layout.fields[5].offset = 36;  // a float64 past the 40-byte point
  EXPECT_NE(refused(c).find("does not fit"), std::string::npos);
  c = OusterLike(false);
  c.layout.fields[2].count = 0xFFFFFFFF;
  EXPECT_NE(refused(c).find("does not fit"), std::string::npos);
  c = OusterLike(false);
  c.data.resize(c.data.size() - 1);
  EXPECT_NE(refused(c).find("data holds"), std::string::npos);
  c = OusterLike(false);
  c.layout.row_step = 100;
  EXPECT_NE(refused(c).find("row_step"), std::string::npos);
  c = OusterLike(false);
  c.layout.width = 1u << 20;
  c.layout.height = 1u << 20;
  EXPECT_NE(refused(c).find("is over"), std::string::npos);
}

}  // namespace
}  // namespace lidarcast
