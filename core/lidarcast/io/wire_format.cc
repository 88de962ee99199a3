#include "lidarcast/io/wire_format.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "absl/strings/str_cat.h"

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the wire format is little-endian");

namespace lidarcast {
namespace {

float ReadFloat(const char* p) {
  float v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

void AppendFloat(std::string* out, float v) {
  char b[sizeof v];
  std::memcpy(b, &v, sizeof v);
  out->append(b, sizeof v);
}

}  // namespace

absl::StatusOr<PointCloud> DecodePoints(absl::string_view bytes, bool with_intensity,
                                        size_t max_points) {
  const size_t stride = (with_intensity ? 4 : 3) * sizeof(float);
  if (bytes.empty()) return absl::InvalidArgumentError("the scan holds no points");
  if (bytes.size() % stride != 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "scan data of ", bytes.size(), " bytes is not a whole number of ", stride, "-byte points"));
  }
  const size_t n = bytes.size() / stride;
  if (n > max_points) {
    return absl::InvalidArgumentError(
        absl::StrCat("the scan has ", n, " points, more than the limit of ", max_points));
  }
  PointCloud cloud;
  cloud.points.resize(n);
  if (with_intensity) cloud.intensity.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const char* p = bytes.data() + i * stride;
    const Eigen::Vector3f xyz(ReadFloat(p), ReadFloat(p + 4), ReadFloat(p + 8));
    if (!xyz.allFinite() || (with_intensity && !std::isfinite(ReadFloat(p + 12)))) {
      return absl::InvalidArgumentError(absl::StrCat("point ", i, " is not finite"));
    }
    cloud.points[i] = xyz;
    if (with_intensity) cloud.intensity[i] = ReadFloat(p + 12);
  }
  return cloud;
}

std::string EncodePoints(const PointCloud& cloud, bool with_intensity) {
  const bool intensity = with_intensity && cloud.has_intensity();
  std::string out;
  out.reserve(cloud.size() * (intensity ? 16 : 12));
  for (size_t i = 0; i < cloud.size(); ++i) {
    for (int k = 0; k < 3; ++k) AppendFloat(&out, cloud.points[i][k]);
    if (with_intensity) AppendFloat(&out, intensity ? cloud.intensity[i] : 0.0f);
  }
  return out;
}

std::string EncodePoints(absl::Span<const Eigen::Vector3f> points) {
  std::string out(points.size() * 3 * sizeof(float), '\0');
  for (size_t i = 0; i < points.size(); ++i) {
    std::memcpy(out.data() + i * 12, points[i].data(), 12);
  }
  return out;
}

std::vector<uint16_t> QuantizeRanges(absl::Span<const float> range, absl::Span<const float> mask,
                                     float threshold) {
  std::vector<uint16_t> codes(range.size());
  if (mask.empty()) {
    for (size_t i = 0; i < range.size(); ++i) codes[i] = QuantizeRange(range[i]);
  } else {
    for (size_t i = 0; i < range.size(); ++i) {
      const uint16_t code = QuantizeRange(range[i]);
      codes[i] = mask[i] >= threshold ? code : uint16_t{0};
    }
  }
  return codes;
}

std::string EncodeRangeImageU16(absl::Span<const uint16_t> codes) {
  std::string out(codes.size() * sizeof(uint16_t), '\0');
  std::memcpy(out.data(), codes.data(), out.size());
  return out;
}

absl::StatusOr<std::vector<float>> DecodeRangeImageU16(absl::string_view bytes, int pixels) {
  if (bytes.size() != static_cast<size_t>(pixels) * sizeof(uint16_t)) {
    return absl::InvalidArgumentError(
        absl::StrCat("a uint16 range image of the model's sensor has ", pixels * 2, " bytes, not ",
                     bytes.size()));
  }
  std::vector<float> range(pixels);
  for (int i = 0; i < pixels; ++i) {
    uint16_t code;
    std::memcpy(&code, bytes.data() + 2 * i, sizeof code);
    range[i] = DequantizeRange(code);
  }
  return range;
}

absl::StatusOr<std::vector<float>> DecodeRangeImageF32(absl::string_view bytes, int pixels) {
  if (bytes.size() != static_cast<size_t>(pixels) * sizeof(float)) {
    return absl::InvalidArgumentError(
        absl::StrCat("a float32 range image of the model's sensor has ", pixels * 4, " bytes, not ",
                     bytes.size()));
  }
  std::vector<float> range(pixels);
  for (int i = 0; i < pixels; ++i) {
    const float r = ReadFloat(bytes.data() + 4 * i);
    if (!std::isfinite(r)) {
      return absl::InvalidArgumentError(absl::StrCat("range image pixel ", i, " is not finite"));
    }
    range[i] = r > 0.0f ? r : -1.0f;
  }
  return range;
}

}  // namespace lidarcast
