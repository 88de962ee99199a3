// A projected scan: per pixel the range of the closest point (-1 where none), and optionally its
// xyz, intensity and the index of the source point.
#pragma once

#include <cstdint>
#include <vector>

namespace lidarcast {

inline constexpr float kInvalidRange = -1.0f;

struct RangeImage {
  int height = 0;
  int width = 0;
  std::vector<float> range;      // height * width, row-major, kInvalidRange where empty
  std::vector<float> xyz;        // height * width * 3, -1 where empty (empty if not requested)
  std::vector<float> intensity;  // height * width, -1 where empty (empty if not requested)
  std::vector<int32_t> index;    // height * width, source point index, -1 where empty

  RangeImage() = default;
  RangeImage(int h, int w) { Reset(h, w, true); }

  // Resizes and fills with the invalid markers, keeping the allocation when the size is unchanged.
  void Reset(int h, int w, bool with_attributes);

  int pixel(int row, int col) const { return row * width + col; }
  float at(int row, int col) const { return range[pixel(row, col)]; }
  bool valid(int row, int col) const { return range[pixel(row, col)] > 0.0f; }
  int64_t valid_count() const;
};

}  // namespace lidarcast
