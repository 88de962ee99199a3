#include "lidarcast/render.h"

#include <gtest/gtest.h>

#include "lidarcast/rgb_image.h"
#include "test_paths.h"

namespace lidarcast {
namespace {

class RenderTest : public testing::TempDirTest {};

TEST_F(RenderTest, RangeImageColoursAndInvalidPixels) {
  std::vector<float> range(4 * 8, -1.0f);
  range[0] = 1.0f;   // near: dark blue end of the map
  range[9] = 85.0f;  // far: yellow end
  const RgbImage img = RenderRangeImage(range, 4, 8, {0.0f, 85.0f, 2});
  ASSERT_EQ(img.width, 8);
  ASSERT_EQ(img.height, 8);
  EXPECT_EQ(img.at(1, 2), ColorMap(1.0f));
  EXPECT_EQ(img.at(1, 3), ColorMap(1.0f));
  EXPECT_EQ(img.at(5, 5), kInvalidPixel);
  EXPECT_GT(img.at(1, 2).g, img.at(0, 0).g);
}

TEST_F(RenderTest, PngRoundTrip) {
  RgbImage img(3, 2, Rgb{1, 2, 3});
  img.at(2, 1) = Rgb{200, 100, 50};
  ASSERT_TRUE(WritePng(dir() / "a.png", img).ok());
  absl::StatusOr<RgbImage> back = ReadPng(dir() / "a.png");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->width, 3);
  EXPECT_EQ(back->height, 2);
  EXPECT_EQ(back->pixels, img.pixels);
}

TEST_F(RenderTest, PngErrors) {
  EXPECT_FALSE(WritePng(dir() / "a.png", RgbImage{}).ok());
  EXPECT_FALSE(WritePng(dir() / "missing" / "a.png", RgbImage(2, 2)).ok());
  EXPECT_FALSE(ReadPng(dir() / "none.png").ok());
}

TEST_F(RenderTest, BirdsEyeDrawsTruthRedAndPredictionBlue) {
  PointCloud truth;
  truth.points = {{10, 0, 0}, {0, 10, 0}};
  PointCloud pred;
  pred.points = {{0, 10, 0}, {-200, 0, 0}};  // the second is out of view
  BirdsEyeOptions o;
  o.extent_m = 20.0f;
  o.size_px = 400;
  const RgbImage img = RenderBirdsEye(truth, &pred, o);
  // x forward is up: (10, 0) is above the centre; y left is left: (0, 10) is left of it.
  EXPECT_EQ(img.at(200, 100), kGroundTruthRed);
  EXPECT_EQ(img.at(100, 200), kPredictionBlue);
}

}  // namespace
}  // namespace lidarcast
