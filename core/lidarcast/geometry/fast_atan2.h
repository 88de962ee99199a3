// A branch-free atan2 that compilers vectorise. Its error is below 4e-7 rad, far below a pixel;
// RangeProjector re-computes the exact reference formula for points that land that close to a
// pixel border, so the fast path never changes which pixel a point gets.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

namespace lidarcast::internal {

inline constexpr float kFastAtan2MaxError = 4e-7f;

inline float FastAtan2(float y, float x) {
  // Odd minimax polynomial for atan on [0, 1], fitted by iteratively re-weighted least squares.
  constexpr float c0 = 0.9999961256980896f;
  constexpr float c1 = -0.3331736922264099f;
  constexpr float c2 = 0.19807815551757812f;
  constexpr float c3 = -0.1323334276676178f;
  constexpr float c4 = 0.07962367683649063f;
  constexpr float c5 = -0.033604227006435394f;
  constexpr float c6 = 0.0068117957562208176f;
  constexpr float kPi = 3.14159265358979f;
  constexpr float kHalfPi = 1.57079632679490f;
  const float ax = std::fabs(x);
  const float ay = std::fabs(y);
  const float mx = std::max(ax, ay);
  const float mn = std::min(ax, ay);
  // mn <= mx, and mn is 0 whenever mx is: no branch, no 0/0.
  const float a = mn / std::max(mx, std::numeric_limits<float>::min());
  const float s = a * a;
  float r = ((((((c6 * s + c5) * s + c4) * s + c3) * s + c2) * s + c1) * s + c0) * a;
  r = ay > ax ? kHalfPi - r : r;
  r = x < 0.0f ? kPi - r : r;
  return y < 0.0f ? -r : r;
}

}  // namespace lidarcast::internal
