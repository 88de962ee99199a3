// Pictures of scans for people: colour-mapped range images and bird's-eye views, in the colours
// of the paper's figures (ground truth red, prediction blue).
#pragma once

#include <string>

#include "absl/types/span.h"
#include "lidarcast/geometry/point_cloud.h"
#include "lidarcast/viz/rgb_image.h"

namespace lidarcast {

inline constexpr Rgb kInvalidPixel{0, 0, 0};
inline constexpr Rgb kGroundTruthRed{220, 30, 30};
inline constexpr Rgb kPredictionBlue{30, 80, 230};

// Viridis-like map of t in [0, 1] (blue for near, yellow for far).
Rgb ColorMap(float t);

struct RangeRenderOptions {
  float min_range = 0.0f;
  float max_range = 85.0f;
  int row_scale = 4;  // each row drawn this many pixels high, since 64 x 2048 is very wide
};

// range has height * width values; pixels with range <= 0 are drawn dark.
RgbImage RenderRangeImage(absl::Span<const float> range, int height, int width,
                          const RangeRenderOptions& options = {});

struct BirdsEyeOptions {
  float extent_m = 50.0f;  // half the side of the square shown, centred on the sensor
  int size_px = 800;
  // A legend (top left: the colours and what they are), a metre scale bar (bottom left), the
  // title (top right, e.g. the step) and the driving direction.
  bool annotate = true;
  std::string title;
  std::string truth_label = "truth";
  std::string prediction_label = "prediction";
};

// The scale bar's length: the longest of 1, 2, 5, 10, 20, 50, ... m within 40% of extent_m.
float ScaleBarMetres(float extent_m);

// Top view: ground truth in red, the optional prediction in blue on top of it.
RgbImage RenderBirdsEye(const PointCloud& ground_truth, const PointCloud* prediction = nullptr,
                        const BirdsEyeOptions& options = {});

}  // namespace lidarcast
