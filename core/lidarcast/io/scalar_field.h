// Numeric fields of binary point records, as PCD, PLY and ROS PointCloud2 describe them: a type,
// an offset in the record and a byte order.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/geometry/point_cloud.h"

namespace lidarcast {

enum class ScalarType : uint8_t {
  kInt8,
  kUint8,
  kInt16,
  kUint16,
  kInt32,
  kUint32,
  kInt64,
  kUint64,
  kFloat32,
  kFloat64
};

size_t ScalarSize(ScalarType type);
bool IsFloating(ScalarType type);
const char* ScalarTypeName(ScalarType type);

// The value at bytes (ScalarSize(type) of them), stored little or big endian.
double LoadScalar(const uint8_t* bytes, ScalarType type, bool big_endian);
// value converted to type (integers rounded and clamped to the type's range), little endian.
void StoreScalar(double value, ScalarType type, uint8_t* bytes);

// One field of a record: where it is and what it holds.
struct ScalarField {
  std::string name;
  ScalarType type = ScalarType::kFloat32;
  size_t offset = 0;  // bytes from the start of the record
  size_t count = 1;   // consecutive values
};

// Turns records holding fields named x, y, z and optionally a return strength (intensity;
// CloudCompare's PLY: scalar_intensity; reflectance) into points, in the first value of each.
// Points that are not finite or at exactly (0, 0, 0), the drivers' mark of no return, are dropped.
class PointRecordDecoder {
 public:
  // record_size: the bytes of one record; every field must lie inside it.
  static absl::StatusOr<PointRecordDecoder> Create(const std::vector<ScalarField>& fields,
                                                   size_t record_size, bool big_endian);
  bool has_intensity() const { return intensity_.has_value(); }
  void Append(const uint8_t* record, PointCloud* cloud) const;

 private:
  ScalarField x_, y_, z_;
  std::optional<ScalarField> intensity_;
  bool big_endian_ = false;
};

}  // namespace lidarcast
