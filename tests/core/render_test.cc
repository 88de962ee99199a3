#include "lidarcast/viz/render.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "lidarcast/viz/rgb_image.h"
#include "lidarcast/viz/text_overlay.h"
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

int CountPixels(const RgbImage& img, Rgb colour, int x0, int y0, int x1, int y1) {
  int n = 0;
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) n += img.at(x, y) == colour;
  }
  return n;
}

TEST_F(RenderTest, BirdsEyeHasALegendAScaleBarAndATitle) {
  BirdsEyeOptions o;
  o.extent_m = 50.0f;
  o.size_px = 800;
  o.title = "step 5";
  const PointCloud empty;
  const RgbImage plain = [&] {
    BirdsEyeOptions bare = o;
    bare.annotate = false;
    return RenderBirdsEye(empty, &empty, bare);
  }();
  const RgbImage img = RenderBirdsEye(empty, &empty, o);
  // Legend, top left: a red and a blue swatch, and dark label text beside them.
  EXPECT_EQ(CountPixels(img, kGroundTruthRed, 0, 0, 60, 60), 12 * 12);
  EXPECT_EQ(CountPixels(img, kPredictionBlue, 0, 0, 60, 60), 12 * 12);
  EXPECT_EQ(CountPixels(plain, kGroundTruthRed, 0, 0, 800, 800), 0);
  int dark = 0;
  for (int y = 10; y < 50; ++y) {
    for (int x = 40; x < 140; ++x) dark += img.at(x, y).r < 100;
  }
  if (TextOverlayAvailable()) {
    EXPECT_GT(dark, 40) << "no legend text";
  }
  // Scale bar, bottom left: 20 m (the longest nice length within 40% of 50 m) at 8 px per m.
  EXPECT_FLOAT_EQ(ScaleBarMetres(50.0f), 20.0f);
  EXPECT_FLOAT_EQ(ScaleBarMetres(20.0f), 5.0f);
  EXPECT_FLOAT_EQ(ScaleBarMetres(2.0f), 1.0f);  // never below 1 m
  const int bar_row = 800 - 16;
  int run = 0, longest = 0;
  for (int x = 0; x < 800; ++x) {
    run = img.at(x, bar_row) == Rgb{0, 0, 0} ? run + 1 : 0;
    longest = std::max(longest, run);
  }
  EXPECT_EQ(longest, 160);
  // Title, top right.
  int title_ink = 0;
  for (int y = 5; y < 30; ++y) {
    for (int x = 700; x < 800; ++x) title_ink += img.at(x, y).r < 100;
  }
  if (TextOverlayAvailable()) {
    EXPECT_GT(title_ink, 20) << "no title";
  }
  EXPECT_EQ(CountPixels(plain, Rgb{255, 255, 255}, 700, 5, 800, 30), 100 * 25);
}

}  // namespace
}  // namespace lidarcast
