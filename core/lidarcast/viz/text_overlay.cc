#include "lidarcast/viz/text_overlay.h"

#ifdef LIDARCAST_WITH_CAIRO
#include <cairo.h>
#endif

#include <algorithm>
#include <cstdint>
#include <string>

namespace lidarcast {

#ifdef LIDARCAST_WITH_CAIRO
namespace {

void SelectFont(cairo_t* cr, const TextStyle& style) {
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL,
                         style.bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, style.size_px);
}

}  // namespace

void DrawText(RgbImage& image, double x, double y, std::string_view text, const TextStyle& style) {
  if (image.width <= 0 || image.height <= 0 || text.empty()) return;
  // Cairo draws into its own 32-bit pixels: copy the image in, draw, copy it back.
  cairo_surface_t* surface =
      cairo_image_surface_create(CAIRO_FORMAT_RGB24, image.width, image.height);
  if (cairo_surface_status(surface) != CAIRO_STATUS_SUCCESS) {
    cairo_surface_destroy(surface);
    return;
  }
  cairo_surface_flush(surface);
  unsigned char* data = cairo_image_surface_get_data(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  for (int v = 0; v < image.height; ++v) {
    auto* row = reinterpret_cast<uint32_t*>(data + static_cast<size_t>(v) * stride);
    for (int u = 0; u < image.width; ++u) {
      const Rgb& p = image.at(u, v);
      row[u] = (uint32_t{p.r} << 16) | (uint32_t{p.g} << 8) | uint32_t{p.b};
    }
  }
  cairo_surface_mark_dirty(surface);
  cairo_t* cr = cairo_create(surface);
  SelectFont(cr, style);
  cairo_set_source_rgb(cr, style.color.r / 255.0, style.color.g / 255.0, style.color.b / 255.0);
  cairo_move_to(cr, x, y);
  const std::string owned(text);
  cairo_show_text(cr, owned.c_str());
  cairo_destroy(cr);
  cairo_surface_flush(surface);
  for (int v = 0; v < image.height; ++v) {
    const auto* row = reinterpret_cast<const uint32_t*>(data + static_cast<size_t>(v) * stride);
    for (int u = 0; u < image.width; ++u) {
      const uint32_t q = row[u];
      image.at(u, v) =
          Rgb{static_cast<uint8_t>(q >> 16), static_cast<uint8_t>(q >> 8), static_cast<uint8_t>(q)};
    }
  }
  cairo_surface_destroy(surface);
}

double TextWidth(std::string_view text, const TextStyle& style) {
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, 1, 1);
  cairo_t* cr = cairo_create(surface);
  SelectFont(cr, style);
  cairo_text_extents_t extents{};
  const std::string owned(text);
  cairo_text_extents(cr, owned.c_str(), &extents);
  cairo_destroy(cr);
  cairo_surface_destroy(surface);
  return extents.x_advance;
}

bool TextOverlayAvailable() { return true; }

#else

bool TextOverlayAvailable() { return false; }
void DrawText(RgbImage&, double, double, std::string_view, const TextStyle&) {}
double TextWidth(std::string_view, const TextStyle&) { return 0.0; }

#endif  // LIDARCAST_WITH_CAIRO

void FillRect(RgbImage& image, int x0, int y0, int x1, int y1, Rgb color) {
  x0 = std::max(x0, 0);
  y0 = std::max(y0, 0);
  x1 = std::min(x1, image.width);
  y1 = std::min(y1, image.height);
  for (int v = y0; v < y1; ++v) {
    for (int u = x0; u < x1; ++u) image.at(u, v) = color;
  }
}

}  // namespace lidarcast
