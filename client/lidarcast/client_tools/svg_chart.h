// A small SVG chart (axes with ticks, points, lines, bars, reference lines, a legend) for reports
// that must open without fetching anything.
#pragma once

#include <array>
#include <string>
#include <utility>
#include <vector>

namespace lidarcast::client {

// Escapes &, <, >, " and ' for HTML text and attribute values.
std::string HtmlEscape(const std::string& text);

// Up to about `target` round tick values (1, 2 or 5 times a power of ten apart) covering [lo, hi].
std::vector<double> NiceTicks(double lo, double hi, int target = 6);

class SvgChart {
 public:
  SvgChart(std::string title, std::string x_label, std::string y_label, int width = 760,
           int height = 300);

  // The data range; unset, it is taken from what was added (with 0 in the y range).
  void SetXRange(double lo, double hi);
  void SetYRange(double lo, double hi);

  using Series = std::vector<std::pair<double, double>>;
  void AddPoints(const Series& points, const std::string& colour, const std::string& label);
  void AddLine(const Series& points, const std::string& colour, const std::string& label,
               bool dashed = false);
  // Bars from (x_lo, x_hi, height).
  void AddBars(const std::vector<std::array<double, 3>>& bars, const std::string& colour,
               const std::string& label);
  void AddHorizontalLine(double y, const std::string& colour, const std::string& label);
  void AddVerticalLine(double x, const std::string& colour, const std::string& label);

  std::string Render() const;

 private:
  struct Mark {
    enum Kind { kPoints, kLine, kBars, kHLine, kVLine } kind;
    Series points;
    std::vector<std::array<double, 3>> bars;
    double at = 0;
    std::string colour, label;
    bool dashed = false;
  };
  void Extend(double x, double y);

  std::string title_, x_label_, y_label_;
  int width_, height_;
  bool x_fixed_ = false, y_fixed_ = false;
  double x_lo_ = 0, x_hi_ = 0, y_lo_ = 0, y_hi_ = 0;
  bool any_ = false;
  std::vector<Mark> marks_;
};

}  // namespace lidarcast::client
