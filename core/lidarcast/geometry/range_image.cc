#include "lidarcast/geometry/range_image.h"

#include <algorithm>

namespace lidarcast {

void RangeImage::Reset(int h, int w, bool with_attributes) {
  height = h;
  width = w;
  const size_t n = static_cast<size_t>(h) * static_cast<size_t>(w);
  range.assign(n, kInvalidRange);
  index.assign(n, -1);
  if (with_attributes) {
    xyz.assign(n * 3, -1.0f);
    intensity.assign(n, -1.0f);
  } else {
    xyz.clear();
    intensity.clear();
  }
}

int64_t RangeImage::valid_count() const {
  return std::count_if(range.begin(), range.end(), [](float r) { return r > 0.0f; });
}

}  // namespace lidarcast
