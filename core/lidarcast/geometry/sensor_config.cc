#include "lidarcast/geometry/sensor_config.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "lidarcast/base/file_util.h"
#include "lidarcast/base/status_macros.h"

namespace lidarcast {
namespace {

constexpr double kDegToRad = M_PI / 180.0;
constexpr int kMaxHeight = 1024;
constexpr int kMaxWidth = 16384;

// Values from the manufacturers' data sheets; the width is the number of firings per turn at 10 Hz.
std::vector<SensorConfig> Presets() {
  return {
      // Velodyne HDL-64E as set up in KITTI and in the reference implementation.
      {"hdl64e", 64, 2048, 3.0, -25.0, 1.0, 85.0},
      // The same sensor with the paper's predicted range for Apollo-SouthBay.
      {"apollo", 64, 2048, 3.0, -25.0, 1.0, 110.0},
      // Velodyne VLP-16: 16 beams over +-15 deg, 0.2 deg azimuth at 10 Hz, 100 m.
      {"vlp16", 16, 1800, 15.0, -15.0, 0.5, 100.0},
      // Velodyne VLP-32C: 32 beams from +15 to -25 deg, 0.2 deg azimuth at 10 Hz, 200 m.
      {"vlp32c", 32, 1800, 15.0, -25.0, 0.5, 200.0},
      // Ouster OS1-64 / OS1-128: 45 deg vertical field, 1024 columns at 10 Hz, 120 m.
      {"os1-64", 64, 1024, 22.5, -22.5, 0.5, 120.0},
      {"os1-128", 128, 1024, 22.5, -22.5, 0.5, 120.0},
  };
}

absl::Status FieldError(absl::string_view field, absl::string_view why) {
  return absl::InvalidArgumentError(absl::StrCat("sensor config: ", field, " ", why));
}

template <typename T>
absl::Status ReadField(const nlohmann::json& object, const char* key, T* out) {
  if (!object.contains(key)) return absl::OkStatus();
  const nlohmann::json& value = object.at(key);
  if constexpr (std::is_same_v<T, std::string>) {
    if (!value.is_string()) return FieldError(key, "must be a string");
  } else if constexpr (std::is_integral_v<T>) {
    if (!value.is_number_integer()) return FieldError(key, "must be an integer");
    const int64_t wide = value.get<int64_t>();
    if (wide < std::numeric_limits<T>::min() || wide > std::numeric_limits<T>::max()) {
      return FieldError(key, "is out of range");
    }
  } else {
    if (!value.is_number()) return FieldError(key, "must be a number");
  }
  *out = value.get<T>();
  return absl::OkStatus();
}

}  // namespace

double SensorConfig::fov_up_rad() const { return fov_up_deg * kDegToRad; }
double SensorConfig::fov_down_rad() const { return fov_down_deg * kDegToRad; }

double SensorConfig::fov_rad() const {
  // The reference's |up| + |down|; the same as up - down whenever the horizon is in the field.
  const double up = fov_up_rad();
  const double down = fov_down_rad();
  if (up >= 0.0 && down <= 0.0) return std::abs(down) + std::abs(up);
  return up - down;
}

absl::Status SensorConfig::Validate() const {
  if (height < 1 || height > kMaxHeight) {
    return FieldError("height", absl::StrCat("must be in [1, ", kMaxHeight, "], got ", height));
  }
  if (width < 4 || width > kMaxWidth) {
    return FieldError("width", absl::StrCat("must be in [4, ", kMaxWidth, "], got ", width));
  }
  for (const auto& [field, value] :
       {std::pair{"fov_up_deg", fov_up_deg}, std::pair{"fov_down_deg", fov_down_deg},
        std::pair{"min_range_m", min_range_m}, std::pair{"max_range_m", max_range_m},
        std::pair{"scan_rate_hz", scan_rate_hz}}) {
    if (!std::isfinite(value)) return FieldError(field, "must be finite");
  }
  if (scan_rate_hz < 0.1 || scan_rate_hz > 1000.0) {
    return FieldError("scan_rate_hz", absl::StrCat("must be in [0.1, 1000], got ", scan_rate_hz));
  }
  if (fov_up_deg > 90.0 || fov_down_deg < -90.0) {
    return FieldError("fov_up_deg/fov_down_deg", "must lie within [-90, 90] degrees");
  }
  if (!(fov_up_deg > fov_down_deg)) {
    return FieldError("fov_up_deg", absl::StrCat("(", fov_up_deg, ") must be above fov_down_deg (",
                                                 fov_down_deg, ")"));
  }
  if (min_range_m < 0.0) return FieldError("min_range_m", "must not be negative");
  if (!(max_range_m > min_range_m)) {
    return FieldError("max_range_m", absl::StrCat("(", max_range_m, ") must be above min_range_m (",
                                                  min_range_m, ")"));
  }
  return absl::OkStatus();
}

bool SensorConfig::operator==(const SensorConfig& o) const {
  return name == o.name && height == o.height && width == o.width && fov_up_deg == o.fov_up_deg &&
         fov_down_deg == o.fov_down_deg && min_range_m == o.min_range_m &&
         max_range_m == o.max_range_m && scan_rate_hz == o.scan_rate_hz;
}

absl::StatusOr<SensorConfig> SensorPreset(absl::string_view name) {
  const std::string key = absl::AsciiStrToLower(name);
  for (const SensorConfig& preset : Presets()) {
    if (preset.name == key) return preset;
  }
  return absl::NotFoundError(absl::StrCat("unknown sensor preset '", name,
                                          "'; known: ", absl::StrJoin(SensorPresetNames(), ", ")));
}

std::vector<std::string> SensorPresetNames() {
  std::vector<std::string> names;
  for (const SensorConfig& preset : Presets()) names.push_back(preset.name);
  return names;
}

absl::StatusOr<SensorConfig> SensorConfigFromJson(absl::string_view json_text) {
  nlohmann::json object =
      nlohmann::json::parse(std::string(json_text), nullptr, /*allow_exceptions=*/false);
  if (object.is_discarded()) return absl::InvalidArgumentError("sensor config: not valid JSON");
  if (!object.is_object()) return absl::InvalidArgumentError("sensor config: expected an object");
  static const char* kKeys[] = {"preset",      "name",        "height",
                                "width",       "fov_up_deg",  "fov_down_deg",
                                "min_range_m", "max_range_m", "scan_rate_hz"};
  for (const auto& item : object.items()) {
    if (std::find(std::begin(kKeys), std::end(kKeys), item.key()) == std::end(kKeys)) {
      return FieldError(item.key(), "is not a known field");
    }
  }
  SensorConfig config;
  std::string preset = "hdl64e";
  absl::Status status = ReadField(object, "preset", &preset);
  if (!status.ok()) return status;
  LIDARCAST_ASSIGN_OR_RETURN(SensorConfig base, SensorPreset(preset));
  config = std::move(base);
  if (!object.contains("name") && object.contains("preset") && object.size() > 1) {
    config.name = "custom";
  }
  for (absl::Status s :
       {ReadField(object, "name", &config.name), ReadField(object, "height", &config.height),
        ReadField(object, "width", &config.width),
        ReadField(object, "fov_up_deg", &config.fov_up_deg),
        ReadField(object, "fov_down_deg", &config.fov_down_deg),
        ReadField(object, "min_range_m", &config.min_range_m),
        ReadField(object, "max_range_m", &config.max_range_m),
        ReadField(object, "scan_rate_hz", &config.scan_rate_hz)}) {
    if (!s.ok()) return s;
  }
  status = config.Validate();
  if (!status.ok()) return status;
  return config;
}

std::string SensorConfigToJson(const SensorConfig& c) {
  nlohmann::json object = {{"name", c.name},
                           {"height", c.height},
                           {"width", c.width},
                           {"fov_up_deg", c.fov_up_deg},
                           {"fov_down_deg", c.fov_down_deg},
                           {"min_range_m", c.min_range_m},
                           {"max_range_m", c.max_range_m},
                           {"scan_rate_hz", c.scan_rate_hz}};
  return object.dump(2);
}

absl::StatusOr<SensorConfig> LoadSensorConfig(absl::string_view preset_or_path) {
  absl::StatusOr<SensorConfig> preset = SensorPreset(preset_or_path);
  if (preset.ok()) return preset;
  absl::StatusOr<std::string> text = ReadFileBytes(std::string(preset_or_path));
  if (!text.ok()) {
    return absl::NotFoundError(absl::StrCat("'", preset_or_path, "' is neither a sensor preset (",
                                            absl::StrJoin(SensorPresetNames(), ", "),
                                            ") nor a readable JSON file"));
  }
  absl::StatusOr<SensorConfig> config = SensorConfigFromJson(*text);
  if (!config.ok()) {
    return absl::Status(config.status().code(),
                        absl::StrCat(preset_or_path, ": ", config.status().message()));
  }
  return config;
}

}  // namespace lidarcast
