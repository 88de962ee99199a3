// The byte layouts scans and predictions travel in (see proto/lidarcast/v1/lidarcast.proto),
// shared by the server and the client library: packed little-endian float32 points and uint16
// range images with 0 for "no point". Decoders validate everything a client can get wrong.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/types/span.h"
#include "lidarcast/geometry/point_cloud.h"

namespace lidarcast {

// Metres per unit of the uint16 range encodings: 2 mm steps, up to 131 m.
inline constexpr float kWireRangeScaleM = 0.002f;
// The farthest range a code holds (65534 steps; 65535 and up are not encoded).
inline constexpr float kWireMaxRangeM = 65534 * kWireRangeScaleM;

// N * 12 (xyz) or N * 16 (xyzi) bytes. Rejects empty scans, sizes that are not a whole number of
// points, more than max_points points and non-finite values, naming the first bad point.
absl::StatusOr<PointCloud> DecodePoints(absl::string_view bytes, bool with_intensity,
                                        size_t max_points);
std::string EncodePoints(const PointCloud& cloud, bool with_intensity);
// Points only (xyz) from a flat (N, 3) float buffer, e.g. a predicted frame.
std::string EncodePoints(absl::Span<const Eigen::Vector3f> points);

// Range in metres to the uint16 code (0 for <= 0, non-finite or beyond the code's range): the
// nearest step, halves away from zero. Inline, so that loops over images vectorise.
inline uint16_t QuantizeRange(float range_m) {
  // std::round(q) for q > 0, without branches or calls: trunc(q) plus one where the fraction
  // (exact in float below 2^23) is at least a half. round(q) >= 65535 exactly when
  // q >= 65534.5; inf and NaN fail the tests too.
  const float q = range_m / kWireRangeScaleM;
  const bool valid = (range_m > 0.0f) & (q < 65534.5f);
  const float kept = valid ? q : 0.0f;
  const auto whole = static_cast<int32_t>(kept);
  const int32_t code = whole + static_cast<int32_t>(kept - static_cast<float>(whole) >= 0.5f);
  return valid ? static_cast<uint16_t>(code < 1 ? 1 : code) : uint16_t{0};
}
inline float DequantizeRange(uint16_t code) {
  return code == 0 ? -1.0f : static_cast<float>(code) * kWireRangeScaleM;
}

// Ranges (-1 = invalid) to codes; with a mask, pixels whose probability is below threshold get 0.
std::vector<uint16_t> QuantizeRanges(absl::Span<const float> range,
                                     absl::Span<const float> mask = {}, float threshold = 0.5f);
std::string EncodeRangeImageU16(absl::Span<const uint16_t> codes);

// height * width uint16 codes; the result holds metres with -1 at invalid pixels.
absl::StatusOr<std::vector<float>> DecodeRangeImageU16(absl::string_view bytes, int pixels);
// height * width float32 metres, <= 0 invalid; rejects non-finite values.
absl::StatusOr<std::vector<float>> DecodeRangeImageF32(absl::string_view bytes, int pixels);

}  // namespace lidarcast
