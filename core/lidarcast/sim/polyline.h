// A 2D polyline parametrised by arc length: roads, lanes and sidewalks.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace lidarcast::sim {

class Polyline {
 public:
  Polyline() = default;
  explicit Polyline(std::vector<Eigen::Vector2f> points);

  const std::vector<Eigen::Vector2f>& points() const { return points_; }
  float length() const { return s_.empty() ? 0.0f : s_.back(); }
  bool empty() const { return points_.size() < 2; }
  // Position and unit direction at arc length s, clamped to the ends.
  Eigen::Vector2f At(float s) const;
  Eigen::Vector2f Direction(float s) const;
  // The same path shifted to the right of its direction of travel (negative: to the left).
  Polyline Offset(float right) const;
  // The part between arc lengths [begin, end].
  Polyline Slice(float begin, float end) const;
  Polyline Reversed() const;
  // Points every `step` metres along the path (ends included).
  std::vector<Eigen::Vector2f> Resample(float step) const;
  // Appends other (its first point is dropped when it coincides with our last).
  void Extend(const Polyline& other);
  // Distance from p to the nearest point of the path.
  float Distance(const Eigen::Vector2f& p) const;

 private:
  int Segment(float s) const;
  std::vector<Eigen::Vector2f> points_;
  std::vector<float> s_;
};

// Cubic Bezier from p0 leaving along d0 to p1 arriving along d1, sampled every ~step metres.
Polyline Connector(const Eigen::Vector2f& p0, const Eigen::Vector2f& d0, const Eigen::Vector2f& p1,
                   const Eigen::Vector2f& d1, float step);

}  // namespace lidarcast::sim
