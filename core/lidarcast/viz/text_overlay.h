// Text and simple marks drawn onto an RgbImage: legends, scales and titles of the pictures
// (Cairo, with fontconfig's sans-serif face).
#pragma once

#include <string_view>

#include "lidarcast/viz/rgb_image.h"

namespace lidarcast {

struct TextStyle {
  double size_px = 14.0;
  Rgb color{0, 0, 0};
  bool bold = false;
};

// Whether text is drawn: the library was built with Cairo (without it DrawText draws nothing and
// TextWidth is 0).
bool TextOverlayAvailable();

// Draws text with the left end of its baseline at (x, y); clipped at the image's edges.
void DrawText(RgbImage& image, double x, double y, std::string_view text,
              const TextStyle& style = {});

// Width in pixels that DrawText gives the text.
double TextWidth(std::string_view text, const TextStyle& style = {});

// Fills the rectangle [x0, x1) x [y0, y1), clipped at the image's edges.
void FillRect(RgbImage& image, int x0, int y0, int x1, int y1, Rgb color);

}  // namespace lidarcast
