#include "lidarcast/sim/polyline.h"

#include <algorithm>
#include <cmath>

namespace lidarcast::sim {
namespace {

Eigen::Vector2f RightOf(const Eigen::Vector2f& d) { return {d.y(), -d.x()}; }

}  // namespace

Polyline::Polyline(std::vector<Eigen::Vector2f> points) : points_(std::move(points)) {
  s_.resize(points_.size(), 0.0f);
  for (size_t i = 1; i < points_.size(); ++i) {
    s_[i] = s_[i - 1] + (points_[i] - points_[i - 1]).norm();
  }
}

int Polyline::Segment(float s) const {
  const auto it = std::upper_bound(s_.begin(), s_.end(), s);
  const int i = static_cast<int>(it - s_.begin()) - 1;
  return std::clamp(i, 0, static_cast<int>(points_.size()) - 2);
}

Eigen::Vector2f Polyline::At(float s) const {
  if (points_.size() == 1) return points_[0];
  const int i = Segment(s);
  const float len = s_[i + 1] - s_[i];
  const float t = len > 0.0f ? std::clamp((s - s_[i]) / len, 0.0f, 1.0f) : 0.0f;
  return points_[i] + t * (points_[i + 1] - points_[i]);
}

Eigen::Vector2f Polyline::Direction(float s) const {
  if (points_.size() < 2) return {1.0f, 0.0f};
  const int i = Segment(s);
  const Eigen::Vector2f d = points_[i + 1] - points_[i];
  return d.norm() > 0.0f ? Eigen::Vector2f(d.normalized()) : Eigen::Vector2f(1.0f, 0.0f);
}

Polyline Polyline::Offset(float right) const {
  std::vector<Eigen::Vector2f> out;
  out.reserve(points_.size());
  for (size_t i = 0; i < points_.size(); ++i) {
    // Averaged normal at the vertex: keeps the offset path continuous on bends.
    Eigen::Vector2f d = Eigen::Vector2f::Zero();
    if (i > 0) d += (points_[i] - points_[i - 1]).normalized();
    if (i + 1 < points_.size()) d += (points_[i + 1] - points_[i]).normalized();
    if (d.norm() < 1e-6f) d = Eigen::Vector2f(1, 0);
    out.push_back(points_[i] + right * RightOf(d.normalized()));
  }
  return Polyline(std::move(out));
}

Polyline Polyline::Slice(float begin, float end) const {
  begin = std::clamp(begin, 0.0f, length());
  end = std::clamp(end, begin, length());
  std::vector<Eigen::Vector2f> out = {At(begin)};
  for (size_t i = 0; i < points_.size(); ++i) {
    if (s_[i] > begin && s_[i] < end) out.push_back(points_[i]);
  }
  out.push_back(At(end));
  return Polyline(std::move(out));
}

Polyline Polyline::Reversed() const {
  return Polyline(std::vector<Eigen::Vector2f>(points_.rbegin(), points_.rend()));
}

std::vector<Eigen::Vector2f> Polyline::Resample(float step) const {
  std::vector<Eigen::Vector2f> out;
  const int n = std::max(1, static_cast<int>(std::ceil(length() / step)));
  for (int i = 0; i <= n; ++i) out.push_back(At(length() * i / n));
  return out;
}

void Polyline::Extend(const Polyline& other) {
  if (other.points_.empty()) return;
  std::vector<Eigen::Vector2f> pts = points_;
  size_t first = 0;
  if (!pts.empty() && (pts.back() - other.points_.front()).norm() < 1e-4f) first = 1;
  pts.insert(pts.end(), other.points_.begin() + first, other.points_.end());
  *this = Polyline(std::move(pts));
}

float Polyline::Distance(const Eigen::Vector2f& p) const {
  float best = std::numeric_limits<float>::max();
  for (size_t i = 0; i + 1 < points_.size(); ++i) {
    const Eigen::Vector2f a = points_[i];
    const Eigen::Vector2f ab = points_[i + 1] - a;
    const float len2 = ab.squaredNorm();
    const float t = len2 > 0.0f ? std::clamp((p - a).dot(ab) / len2, 0.0f, 1.0f) : 0.0f;
    best = std::min(best, (a + t * ab - p).norm());
  }
  if (points_.size() == 1) best = (points_[0] - p).norm();
  return best;
}

Polyline Connector(const Eigen::Vector2f& p0, const Eigen::Vector2f& d0, const Eigen::Vector2f& p1,
                   const Eigen::Vector2f& d1, float step) {
  const float reach = (p1 - p0).norm() / 3.0f;
  const Eigen::Vector2f c0 = p0 + reach * d0;
  const Eigen::Vector2f c1 = p1 - reach * d1;
  const int n = std::max(2, static_cast<int>(std::ceil(3.0f * reach / step)));
  std::vector<Eigen::Vector2f> pts;
  for (int i = 0; i <= n; ++i) {
    const float t = static_cast<float>(i) / n;
    const float u = 1.0f - t;
    pts.push_back(u * u * u * p0 + 3 * u * u * t * c0 + 3 * u * t * t * c1 + t * t * t * p1);
  }
  return Polyline(std::move(pts));
}

}  // namespace lidarcast::sim
