#include "lidarcast/io/ply.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

#include "test_paths.h"

namespace lidarcast {
namespace {

class PlyTest : public testing::TempDirTest {
 protected:
  std::string Read(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  }
};

TEST_F(PlyTest, BinaryWithIntensity) {
  PointCloud c;
  c.points = {{1, 2, 3}, {4, 5, 6}};
  c.intensity = {0.25f, 0.75f};
  ASSERT_TRUE(WritePly(dir() / "c.ply", c).ok());
  const std::string bytes = Read(dir() / "c.ply");
  const size_t end = bytes.find("end_header\n");
  ASSERT_NE(end, std::string::npos);
  const std::string header = bytes.substr(0, end);
  EXPECT_EQ(header.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  EXPECT_NE(header.find("element vertex 2\n"), std::string::npos);
  EXPECT_NE(header.find("property float intensity\n"), std::string::npos);
  const std::string body = bytes.substr(end + 11);
  ASSERT_EQ(body.size(), 2u * 4 * sizeof(float));
  float v[8];
  std::memcpy(v, body.data(), sizeof(v));
  EXPECT_EQ(v[4], 4.0f);
  EXPECT_EQ(v[7], 0.75f);
}

TEST_F(PlyTest, XyzOnly) {
  PointCloud c;
  c.points = {{1, 2, 3}};
  ASSERT_TRUE(WritePly(dir() / "c.ply", c).ok());
  const std::string bytes = Read(dir() / "c.ply");
  EXPECT_EQ(bytes.find("intensity"), std::string::npos);
  EXPECT_EQ(bytes.size() - (bytes.find("end_header\n") + 11), 3 * sizeof(float));
}

TEST_F(PlyTest, UnwritablePathIsAnError) {
  EXPECT_FALSE(WritePly(dir() / "no" / "such" / "c.ply", PointCloud{}).ok());
}

}  // namespace
}  // namespace lidarcast
