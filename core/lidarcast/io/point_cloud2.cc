#include "lidarcast/io/point_cloud2.h"

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/io/scalar_field.h"

namespace lidarcast {
namespace {

constexpr uint64_t kMaxPoints = uint64_t{1} << 24;

}  // namespace

absl::StatusOr<PointCloud> DecodePointCloud2(const PointCloud2Layout& layout,
                                             absl::Span<const uint8_t> data) {
  static constexpr ScalarType kTypes[] = {
      ScalarType::kInt8,  ScalarType::kUint8,  ScalarType::kInt16,   ScalarType::kUint16,
      ScalarType::kInt32, ScalarType::kUint32, ScalarType::kFloat32, ScalarType::kFloat64};
  std::vector<ScalarField> fields;
  for (const PointCloud2Field& f : layout.fields) {
    if (f.datatype < 1 || f.datatype > 8) {
      return absl::InvalidArgumentError(
          absl::StrCat("field '", f.name, "' has datatype ", f.datatype, " (1 to 8)"));
    }
    fields.push_back({f.name, kTypes[f.datatype - 1], f.offset, f.count});
  }
  LIDARCAST_ASSIGN_OR_RETURN(
      const PointRecordDecoder decoder,
      PointRecordDecoder::Create(fields, layout.point_step, layout.is_bigendian));
  const uint64_t points = uint64_t{layout.width} * layout.height;
  if (points > kMaxPoints) {
    return absl::InvalidArgumentError(
        absl::StrCat(layout.width, " x ", layout.height, " points is over ", kMaxPoints));
  }
  if (uint64_t{layout.row_step} < uint64_t{layout.width} * layout.point_step) {
    return absl::InvalidArgumentError(absl::StrCat("row_step ", layout.row_step, " is under ",
                                                   layout.width, " points of ", layout.point_step,
                                                   " bytes"));
  }
  if (data.size() < uint64_t{layout.row_step} * layout.height) {
    return absl::InvalidArgumentError(
        absl::StrCat("data holds ", data.size(), " bytes, ", layout.height, " rows of ",
                     layout.row_step, " need ", uint64_t{layout.row_step} * layout.height));
  }
  PointCloud cloud;
  cloud.points.reserve(points);
  for (uint32_t r = 0; r < layout.height; ++r) {
    const uint8_t* row = data.data() + static_cast<size_t>(r) * layout.row_step;
    for (uint32_t c = 0; c < layout.width; ++c) {
      decoder.Append(row + static_cast<size_t>(c) * layout.point_step, &cloud);
    }
  }
  return cloud;
}

}  // namespace lidarcast
