#include "lidarcast/viz/render.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "lidarcast/viz/text_overlay.h"

namespace lidarcast {
namespace {

// Samples of matplotlib's viridis at t = 0, 0.125, ..., 1.
constexpr std::array<Rgb, 9> kViridis = {{{68, 1, 84},
                                          {71, 44, 122},
                                          {59, 81, 139},
                                          {44, 113, 142},
                                          {33, 144, 141},
                                          {39, 173, 129},
                                          {92, 200, 99},
                                          {170, 220, 50},
                                          {253, 231, 37}}};

uint8_t Lerp(uint8_t a, uint8_t b, float t) {
  return static_cast<uint8_t>(std::lround(a + (static_cast<float>(b) - a) * t));
}

void DrawPoints(const PointCloud& cloud, Rgb color, const BirdsEyeOptions& o, RgbImage* image) {
  const float scale = o.size_px / (2.0f * o.extent_m);
  for (const Eigen::Vector3f& p : cloud.points) {
    // x forward is up in the picture, y left is left.
    const float col = (o.extent_m - p.y()) * scale;
    const float row = (o.extent_m - p.x()) * scale;
    if (!(col >= 0.0f && row >= 0.0f && col < o.size_px && row < o.size_px)) continue;
    image->at(static_cast<int>(col), static_cast<int>(row)) = color;
  }
}

}  // namespace

Rgb ColorMap(float t) {
  if (!(t > 0.0f)) return kViridis.front();
  if (t >= 1.0f) return kViridis.back();
  const float x = t * (kViridis.size() - 1);
  const int i = static_cast<int>(x);
  const float f = x - i;
  const Rgb& a = kViridis[i];
  const Rgb& b = kViridis[i + 1];
  return {Lerp(a.r, b.r, f), Lerp(a.g, b.g, f), Lerp(a.b, b.b, f)};
}

RgbImage RenderRangeImage(absl::Span<const float> range, int height, int width,
                          const RangeRenderOptions& options) {
  const int scale = std::max(1, options.row_scale);
  RgbImage image(width, height * scale, kInvalidPixel);
  const float span = std::max(1e-6f, options.max_range - options.min_range);
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      const size_t px = static_cast<size_t>(row) * width + col;
      if (px >= range.size() || !(range[px] > 0.0f)) continue;
      const Rgb c = ColorMap((range[px] - options.min_range) / span);
      for (int k = 0; k < scale; ++k) image.at(col, row * scale + k) = c;
    }
  }
  return image;
}

float ScaleBarMetres(float extent_m) {
  float best = 1.0f;
  for (float decade = 1.0f; decade <= 1e5f; decade *= 10.0f) {
    for (float m : {1.0f, 2.0f, 5.0f}) {
      if (m * decade <= 0.4f * extent_m) best = m * decade;
    }
  }
  return best;
}

namespace {

constexpr Rgb kInk{0, 0, 0};

void DrawLegend(const PointCloud* prediction, const BirdsEyeOptions& o, RgbImage& image) {
  const TextStyle text{13.0, kInk, false};
  const TextStyle note{12.0, Rgb{90, 90, 90}, false};
  const std::string forward = "+ sensor, up = forward (x)";
  const int rows = prediction != nullptr ? 2 : 1;
  const double label_width =
      std::max({TextWidth(o.truth_label, text),
                prediction != nullptr ? TextWidth(o.prediction_label, text) : 0.0,
                TextWidth(forward, note) - 20});
  const int x0 = 10, y0 = 10, w = 36 + static_cast<int>(label_width), h = 28 + 20 * rows;
  FillRect(image, x0 - 1, y0 - 1, x0 + w + 1, y0 + h + 1, Rgb{120, 120, 120});
  FillRect(image, x0, y0, x0 + w, y0 + h, Rgb{255, 255, 255});
  FillRect(image, x0 + 8, y0 + 8, x0 + 20, y0 + 20, kGroundTruthRed);
  DrawText(image, x0 + 28, y0 + 19, o.truth_label, text);
  if (prediction != nullptr) {
    FillRect(image, x0 + 8, y0 + 28, x0 + 20, y0 + 40, kPredictionBlue);
    DrawText(image, x0 + 28, y0 + 39, o.prediction_label, text);
  }
  DrawText(image, x0 + 8, y0 + 20 * rows + 18, forward, note);
}

void DrawScaleBar(const BirdsEyeOptions& o, RgbImage& image) {
  const float metres = ScaleBarMetres(o.extent_m);
  const int length = static_cast<int>(std::lround(metres * o.size_px / (2.0f * o.extent_m)));
  const int x0 = 16, y = o.size_px - 16;
  FillRect(image, x0, y - 1, x0 + length, y + 1, kInk);
  FillRect(image, x0, y - 6, x0 + 2, y + 1, kInk);
  FillRect(image, x0 + length - 2, y - 6, x0 + length, y + 1, kInk);
  DrawText(image, x0, y - 10, absl::StrCat(metres, " m"), TextStyle{13.0, kInk, false});
}

}  // namespace

RgbImage RenderBirdsEye(const PointCloud& ground_truth, const PointCloud* prediction,
                        const BirdsEyeOptions& options) {
  RgbImage image(options.size_px, options.size_px, Rgb{255, 255, 255});
  DrawPoints(ground_truth, kGroundTruthRed, options, &image);
  if (prediction != nullptr) DrawPoints(*prediction, kPredictionBlue, options, &image);
  // The sensor, as a small black cross.
  const int c = options.size_px / 2;
  for (int d = -3; d <= 3; ++d) {
    if (c + d >= 0 && c + d < options.size_px) {
      image.at(c + d, c) = kInk;
      image.at(c, c + d) = kInk;
    }
  }
  if (!options.annotate || options.size_px < 120) return image;
  DrawLegend(prediction, options, image);
  DrawScaleBar(options, image);
  if (!options.title.empty()) {
    const TextStyle title{15.0, kInk, true};
    DrawText(image, options.size_px - 10 - TextWidth(options.title, title), 24, options.title,
             title);
  }
  return image;
}

}  // namespace lidarcast
