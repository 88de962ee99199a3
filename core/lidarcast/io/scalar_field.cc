#include "lidarcast/io/scalar_field.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace lidarcast {
namespace {

template <typename T>
T LoadAs(const uint8_t* bytes, bool big_endian) {
  uint8_t ordered[sizeof(T)];
  std::memcpy(ordered, bytes, sizeof(T));
  if (big_endian) {  // every machine lidarcast builds for is little-endian
    for (size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(ordered[i], ordered[sizeof(T) - 1 - i]);
  }
  T value;
  std::memcpy(&value, ordered, sizeof(T));
  return value;
}

template <typename T>
void StoreAs(double value, uint8_t* bytes) {
  T v;
  if constexpr (std::is_floating_point_v<T>) {
    v = static_cast<T>(value);
  } else {
    const double lo = static_cast<double>(std::numeric_limits<T>::lowest());
    const double hi = static_cast<double>(std::numeric_limits<T>::max());
    v = std::isnan(value) ? T{0}
        : value <= lo     ? std::numeric_limits<T>::lowest()
        : value >= hi     ? std::numeric_limits<T>::max()
                          : static_cast<T>(std::round(value));
  }
  std::memcpy(bytes, &v, sizeof(T));
}

}  // namespace

void StoreScalar(double value, ScalarType type, uint8_t* bytes) {
  switch (type) {
    case ScalarType::kInt8:
      return StoreAs<int8_t>(value, bytes);
    case ScalarType::kUint8:
      return StoreAs<uint8_t>(value, bytes);
    case ScalarType::kInt16:
      return StoreAs<int16_t>(value, bytes);
    case ScalarType::kUint16:
      return StoreAs<uint16_t>(value, bytes);
    case ScalarType::kInt32:
      return StoreAs<int32_t>(value, bytes);
    case ScalarType::kUint32:
      return StoreAs<uint32_t>(value, bytes);
    case ScalarType::kInt64:
      return StoreAs<int64_t>(value, bytes);
    case ScalarType::kUint64:
      return StoreAs<uint64_t>(value, bytes);
    case ScalarType::kFloat32:
      return StoreAs<float>(value, bytes);
    case ScalarType::kFloat64:
      return StoreAs<double>(value, bytes);
  }
}

size_t ScalarSize(ScalarType type) {
  switch (type) {
    case ScalarType::kInt8:
    case ScalarType::kUint8:
      return 1;
    case ScalarType::kInt16:
    case ScalarType::kUint16:
      return 2;
    case ScalarType::kInt32:
    case ScalarType::kUint32:
    case ScalarType::kFloat32:
      return 4;
    case ScalarType::kInt64:
    case ScalarType::kUint64:
    case ScalarType::kFloat64:
      return 8;
  }
  return 0;
}

bool IsFloating(ScalarType type) {
  return type == ScalarType::kFloat32 || type == ScalarType::kFloat64;
}

const char* ScalarTypeName(ScalarType type) {
  switch (type) {
    case ScalarType::kInt8:
      return "int8";
    case ScalarType::kUint8:
      return "uint8";
    case ScalarType::kInt16:
      return "int16";
    case ScalarType::kUint16:
      return "uint16";
    case ScalarType::kInt32:
      return "int32";
    case ScalarType::kUint32:
      return "uint32";
    case ScalarType::kInt64:
      return "int64";
    case ScalarType::kUint64:
      return "uint64";
    case ScalarType::kFloat32:
      return "float32";
    case ScalarType::kFloat64:
      return "float64";
  }
  return "?";
}

double LoadScalar(const uint8_t* bytes, ScalarType type, bool big_endian) {
  switch (type) {
    case ScalarType::kInt8:
      return static_cast<int8_t>(bytes[0]);
    case ScalarType::kUint8:
      return bytes[0];
    case ScalarType::kInt16:
      return LoadAs<int16_t>(bytes, big_endian);
    case ScalarType::kUint16:
      return LoadAs<uint16_t>(bytes, big_endian);
    case ScalarType::kInt32:
      return LoadAs<int32_t>(bytes, big_endian);
    case ScalarType::kUint32:
      return LoadAs<uint32_t>(bytes, big_endian);
    case ScalarType::kInt64:
      return static_cast<double>(LoadAs<int64_t>(bytes, big_endian));
    case ScalarType::kUint64:
      return static_cast<double>(LoadAs<uint64_t>(bytes, big_endian));
    case ScalarType::kFloat32:
      return LoadAs<float>(bytes, big_endian);
    case ScalarType::kFloat64:
      return LoadAs<double>(bytes, big_endian);
  }
  return 0;
}

absl::StatusOr<PointRecordDecoder> PointRecordDecoder::Create(
    const std::vector<ScalarField>& fields, size_t record_size, bool big_endian) {
  const auto find = [&](absl::string_view name) -> const ScalarField* {
    for (const ScalarField& f : fields) {
      if (f.name == name) return &f;
    }
    return nullptr;
  };
  for (const ScalarField& f : fields) {
    if (f.count == 0 || f.offset > record_size ||
        f.count > (record_size - f.offset) / ScalarSize(f.type)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "field '", f.name, "' (", f.count, " x ", ScalarTypeName(f.type), " at byte ", f.offset,
          ") does not fit a record of ", record_size, " bytes"));
    }
  }
  PointRecordDecoder d;
  d.big_endian_ = big_endian;
  ScalarField* xyz[3] = {&d.x_, &d.y_, &d.z_};
  const char* names[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    const ScalarField* f = find(names[k]);
    if (f == nullptr) {
      std::vector<std::string> have;
      for (const ScalarField& g : fields) have.push_back(g.name);
      return absl::InvalidArgumentError(
          absl::StrCat("no field '", names[k], "' (fields: ", absl::StrJoin(have, ", "), ")"));
    }
    *xyz[k] = *f;
  }
  for (absl::string_view name : {"intensity", "scalar_intensity", "reflectance"}) {
    if (const ScalarField* f = find(name)) {
      d.intensity_ = *f;
      break;
    }
  }
  return d;
}

void PointRecordDecoder::Append(const uint8_t* record, PointCloud* cloud) const {
  const auto load = [&](const ScalarField& f) {
    return static_cast<float>(LoadScalar(record + f.offset, f.type, big_endian_));
  };
  const Eigen::Vector3f p(load(x_), load(y_), load(z_));
  if (!p.allFinite() || (p.x() == 0 && p.y() == 0 && p.z() == 0)) return;
  cloud->points.push_back(p);
  if (intensity_) {
    const float i = load(*intensity_);
    cloud->intensity.push_back(std::isfinite(i) ? i : 0.0f);
  }
}

}  // namespace lidarcast
