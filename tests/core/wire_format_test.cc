#include "lidarcast/io/wire_format.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

namespace lidarcast {
namespace {

// The rule QuantizeRange implements without branches: round to the nearest 2 mm step, halves
// away from zero; 0 for no point, non-finite values and codes of 65535 and up.
uint16_t ReferenceCode(float range_m) {
  if (!(range_m > 0.0f) || !std::isfinite(range_m)) return 0;
  const float code = std::round(range_m / kWireRangeScaleM);
  if (code >= 65535.0f) return 0;
  return static_cast<uint16_t>(std::max(code, 1.0f));
}

TEST(WireFormatTest, RangeCodesRoundToTheNearestStepWithHalvesUp) {
  std::vector<float> ranges = {0.0f,
                               -0.0f,
                               -1.0f,
                               1e-30f,
                               0.0009f,
                               0.001f,
                               0.0011f,
                               0.002f,
                               0.003f,
                               1.0f,
                               12.345f,
                               131.067f,
                               131.068f,
                               131.069f,
                               131.07f,
                               200.0f,
                               std::numeric_limits<float>::infinity(),
                               -std::numeric_limits<float>::infinity(),
                               std::numeric_limits<float>::quiet_NaN(),
                               std::numeric_limits<float>::max(),
                               std::numeric_limits<float>::denorm_min()};
  // Ranges whose quotient lands on, or one float beside, a half step: the ties.
  for (int k = 0; k < 65540; k += 7) {
    const float tie = (static_cast<float>(k) + 0.5f) * kWireRangeScaleM;
    ranges.push_back(tie);
    ranges.push_back(std::nextafter(tie, 0.0f));
    ranges.push_back(std::nextafter(tie, 1e9f));
  }
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> any(-10.0f, 140.0f);
  for (int i = 0; i < 200000; ++i) ranges.push_back(any(rng));
  for (float r : ranges) ASSERT_EQ(QuantizeRange(r), ReferenceCode(r)) << "range " << r;
  // The whole image at once, with and without a mask, gives the same codes.
  std::vector<float> mask(ranges.size());
  for (size_t i = 0; i < mask.size(); ++i) mask[i] = (i % 3 == 0) ? 0.2f : 0.9f;
  const std::vector<uint16_t> plain = QuantizeRanges(ranges);
  const std::vector<uint16_t> masked = QuantizeRanges(ranges, mask, 0.5f);
  for (size_t i = 0; i < ranges.size(); ++i) {
    ASSERT_EQ(plain[i], ReferenceCode(ranges[i])) << i;
    ASSERT_EQ(masked[i], mask[i] >= 0.5f ? ReferenceCode(ranges[i]) : 0) << i;
  }
  EXPECT_EQ(QuantizeRange(0.0009f), 1);  // a point nearer than half a step keeps code 1
  EXPECT_EQ(QuantizeRange(kWireMaxRangeM), 65534);
  EXPECT_EQ(QuantizeRange(131.07f), 0);  // 65535 steps: beyond the code
}

}  // namespace
}  // namespace lidarcast
