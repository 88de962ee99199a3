#include "lidarcast/client_tools/svg_chart.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace lidarcast::client {
namespace {

// Plot area inside the chart's box.
constexpr int kLeft = 64, kRight = 170, kTop = 30, kBottom = 44;

std::string Num(double v) { return absl::StrFormat("%.1f", v); }

std::string TickLabel(double v, double step) {
  if (step >= 1 || v == 0) return absl::StrFormat("%.0f", v);
  const int decimals = std::min(6, static_cast<int>(std::ceil(-std::log10(step) - 1e-9)));
  return absl::StrFormat("%.*f", decimals, v);
}

}  // namespace

std::string HtmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::vector<double> NiceTicks(double lo, double hi, int target) {
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) return {lo};
  const double raw = (hi - lo) / std::max(1, target);
  const double decade = std::pow(10.0, std::floor(std::log10(raw)));
  double step = decade;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * decade;
    if (step >= raw) break;
  }
  std::vector<double> ticks;
  const auto first = static_cast<int64_t>(std::ceil(lo / step - 1e-9));
  for (int64_t k = first;; ++k) {
    const double t = static_cast<double>(k) * step;
    if (t > hi + step * 1e-9) break;
    ticks.push_back(t);
  }
  return ticks;
}

SvgChart::SvgChart(std::string title, std::string x_label, std::string y_label, int width,
                   int height)
    : title_(std::move(title)),
      x_label_(std::move(x_label)),
      y_label_(std::move(y_label)),
      width_(width),
      height_(height) {}

void SvgChart::SetXRange(double lo, double hi) {
  x_fixed_ = true;
  x_lo_ = lo;
  x_hi_ = hi;
}

void SvgChart::SetYRange(double lo, double hi) {
  y_fixed_ = true;
  y_lo_ = lo;
  y_hi_ = hi;
}

void SvgChart::Extend(double x, double y) {
  if (!std::isfinite(x) || !std::isfinite(y)) return;
  if (!any_) {
    if (!x_fixed_) x_lo_ = x_hi_ = x;
    if (!y_fixed_) y_lo_ = y_hi_ = 0;
    any_ = true;
  }
  if (!x_fixed_) {
    x_lo_ = std::min(x_lo_, x);
    x_hi_ = std::max(x_hi_, x);
  }
  if (!y_fixed_) {
    y_lo_ = std::min(y_lo_, y);
    y_hi_ = std::max(y_hi_, y);
  }
}

void SvgChart::AddPoints(const Series& points, const std::string& colour,
                         const std::string& label) {
  for (const auto& [x, y] : points) Extend(x, y);
  marks_.push_back({Mark::kPoints, points, {}, 0, colour, label, false});
}

void SvgChart::AddLine(const Series& points, const std::string& colour, const std::string& label,
                       bool dashed) {
  for (const auto& [x, y] : points) Extend(x, y);
  marks_.push_back({Mark::kLine, points, {}, 0, colour, label, dashed});
}

void SvgChart::AddBars(const std::vector<std::array<double, 3>>& bars, const std::string& colour,
                       const std::string& label) {
  for (const auto& b : bars) {
    Extend(b[0], b[2]);
    Extend(b[1], b[2]);
  }
  marks_.push_back({Mark::kBars, {}, bars, 0, colour, label, false});
}

void SvgChart::AddHorizontalLine(double y, const std::string& colour, const std::string& label) {
  if (any_)
    Extend(x_lo_, y);
  else
    Extend(0, y);
  marks_.push_back({Mark::kHLine, {}, {}, y, colour, label, true});
}

void SvgChart::AddVerticalLine(double x, const std::string& colour, const std::string& label) {
  Extend(x, any_ ? y_lo_ : 0);
  marks_.push_back({Mark::kVLine, {}, {}, x, colour, label, true});
}

std::string SvgChart::Render() const {
  double x_lo = x_lo_, x_hi = x_hi_, y_lo = y_lo_, y_hi = y_hi_;
  if (!(x_hi > x_lo)) x_hi = x_lo + 1;
  if (!(y_hi > y_lo)) y_hi = y_lo + 1;
  if (!y_fixed_) y_hi += (y_hi - y_lo) * 0.05;
  const double pw = width_ - kLeft - kRight, ph = height_ - kTop - kBottom;
  const auto sx = [&](double x) { return kLeft + (x - x_lo) / (x_hi - x_lo) * pw; };
  const auto sy = [&](double y) { return kTop + ph - (y - y_lo) / (y_hi - y_lo) * ph; };
  const auto clamp_y = [&](double y) { return std::clamp(y, y_lo, y_hi); };

  std::string svg = absl::StrCat(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"", width_, "\" height=\"", height_,
      "\" viewBox=\"0 0 ", width_, " ", height_,
      "\" font-family=\"sans-serif\" font-size=\"12\" role=\"img\">\n", "<title>",
      HtmlEscape(title_), "</title>\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n",
      "<text x=\"", kLeft, "\" y=\"18\" font-size=\"14\" font-weight=\"bold\">", HtmlEscape(title_),
      "</text>\n");
  // Grid and ticks.
  const std::vector<double> xt = NiceTicks(x_lo, x_hi, 8), yt = NiceTicks(y_lo, y_hi, 5);
  const double x_step = xt.size() > 1 ? xt[1] - xt[0] : 1,
               y_step = yt.size() > 1 ? yt[1] - yt[0] : 1;
  for (double t : yt) {
    absl::StrAppend(&svg, "<line x1=\"", kLeft, "\" x2=\"", Num(kLeft + pw), "\" y1=\"", Num(sy(t)),
                    "\" y2=\"", Num(sy(t)), "\" stroke=\"#e4e4e4\"/>", "<text x=\"", kLeft - 6,
                    "\" y=\"", Num(sy(t) + 4), "\" text-anchor=\"end\">", TickLabel(t, y_step),
                    "</text>\n");
  }
  for (double t : xt) {
    absl::StrAppend(&svg, "<line x1=\"", Num(sx(t)), "\" x2=\"", Num(sx(t)), "\" y1=\"", kTop,
                    "\" y2=\"", Num(kTop + ph), "\" stroke=\"#f0f0f0\"/>", "<text x=\"", Num(sx(t)),
                    "\" y=\"", Num(kTop + ph + 16), "\" text-anchor=\"middle\">",
                    TickLabel(t, x_step), "</text>\n");
  }
  absl::StrAppend(&svg, "<rect x=\"", kLeft, "\" y=\"", kTop, "\" width=\"", Num(pw),
                  "\" height=\"", Num(ph), "\" fill=\"none\" stroke=\"#444\"/>\n");
  absl::StrAppend(&svg, "<text x=\"", Num(kLeft + pw / 2), "\" y=\"", height_ - 8,
                  "\" text-anchor=\"middle\">", HtmlEscape(x_label_), "</text>\n");
  absl::StrAppend(&svg, "<text transform=\"translate(14,", Num(kTop + ph / 2),
                  ") rotate(-90)\" text-anchor=\"middle\">", HtmlEscape(y_label_), "</text>\n");
  // Marks, clipped to the plot area (ids unique within one page of charts).
  static std::atomic<int> charts{0};
  const std::string clip = absl::StrCat("plot", charts++);
  absl::StrAppend(&svg, "<clipPath id=\"", clip, "\"><rect x=\"", kLeft, "\" y=\"", kTop,
                  "\" width=\"", Num(pw), "\" height=\"", Num(ph), "\"/></clipPath>\n",
                  "<g clip-path=\"url(#", clip, ")\">\n");
  for (const Mark& m : marks_) {
    switch (m.kind) {
      case Mark::kPoints:
        for (const auto& [x, y] : m.points) {
          absl::StrAppend(&svg, "<circle cx=\"", Num(sx(x)), "\" cy=\"", Num(sy(clamp_y(y))),
                          "\" r=\"1.8\" fill=\"", m.colour, "\" fill-opacity=\"0.75\"/>");
        }
        break;
      case Mark::kLine: {
        std::string path;
        for (const auto& [x, y] : m.points) {
          absl::StrAppend(&path, path.empty() ? "M" : " L", Num(sx(x)), ",", Num(sy(clamp_y(y))));
        }
        absl::StrAppend(&svg, "<path d=\"", path, "\" fill=\"none\" stroke=\"", m.colour,
                        "\" stroke-width=\"2\"", m.dashed ? " stroke-dasharray=\"6 4\"" : "", "/>");
        for (const auto& [x, y] : m.points) {
          absl::StrAppend(&svg, "<circle cx=\"", Num(sx(x)), "\" cy=\"", Num(sy(clamp_y(y))),
                          "\" r=\"3\" fill=\"", m.colour, "\"/>");
        }
        break;
      }
      case Mark::kBars:
        for (const auto& b : m.bars) {
          absl::StrAppend(&svg, "<rect x=\"", Num(sx(b[0])), "\" y=\"", Num(sy(clamp_y(b[2]))),
                          "\" width=\"", Num(std::max(0.5, sx(b[1]) - sx(b[0]) - 1)),
                          "\" height=\"", Num(sy(y_lo) - sy(clamp_y(b[2]))), "\" fill=\"", m.colour,
                          "\"/>");
        }
        break;
      case Mark::kHLine:
        absl::StrAppend(&svg, "<line x1=\"", kLeft, "\" x2=\"", Num(kLeft + pw), "\" y1=\"",
                        Num(sy(m.at)), "\" y2=\"", Num(sy(m.at)), "\" stroke=\"", m.colour,
                        "\" stroke-width=\"2\" stroke-dasharray=\"6 4\"/>");
        break;
      case Mark::kVLine:
        absl::StrAppend(&svg, "<line x1=\"", Num(sx(m.at)), "\" x2=\"", Num(sx(m.at)), "\" y1=\"",
                        kTop, "\" y2=\"", Num(kTop + ph), "\" stroke=\"", m.colour,
                        "\" stroke-width=\"2\" stroke-dasharray=\"6 4\"/>");
        break;
    }
    absl::StrAppend(&svg, "\n");
  }
  absl::StrAppend(&svg, "</g>\n");
  // Legend, right of the plot.
  int row = 0;
  for (const Mark& m : marks_) {
    if (m.label.empty()) continue;
    const double y = kTop + 10 + 18 * row++;
    const double x = kLeft + pw + 12;
    if (m.kind == Mark::kPoints || m.kind == Mark::kBars) {
      absl::StrAppend(&svg, "<rect x=\"", Num(x), "\" y=\"", Num(y - 8), "\" width=\"10\" ",
                      "height=\"10\" fill=\"", m.colour, "\"/>");
    } else {
      absl::StrAppend(&svg, "<line x1=\"", Num(x - 2), "\" x2=\"", Num(x + 14), "\" y1=\"",
                      Num(y - 3), "\" y2=\"", Num(y - 3), "\" stroke=\"", m.colour,
                      "\" stroke-width=\"2\"",
                      m.dashed || m.kind != Mark::kLine ? " stroke-dasharray=\"4 3\"" : "", "/>");
    }
    absl::StrAppend(&svg, "<text x=\"", Num(x + 18), "\" y=\"", Num(y + 1), "\">",
                    HtmlEscape(m.label), "</text>\n");
  }
  absl::StrAppend(&svg, "</svg>\n");
  return svg;
}

}  // namespace lidarcast::client
