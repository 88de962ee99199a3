#include "lidarcast/server/sensor_mismatch.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"

namespace lidarcast::server {

absl::StatusOr<SensorMismatchMode> ParseSensorMismatchMode(absl::string_view text) {
  if (text == "off") return SensorMismatchMode::kOff;
  if (text == "warn") return SensorMismatchMode::kWarn;
  if (text == "refuse") return SensorMismatchMode::kRefuse;
  return absl::InvalidArgumentError(
      absl::StrCat("--sensor_mismatch must be off, warn or refuse, not '", text, "'"));
}

absl::Status SensorMismatchOptions::Validate() const {
  const auto share = [](double v) { return v >= 0 && v <= 1; };
  if (!share(max_outside_fov_share) || !share(max_beyond_range_share))
    return absl::InvalidArgumentError("sensor mismatch shares must lie in [0, 1]");
  if (!(max_points_per_pixel > 0))
    return absl::InvalidArgumentError("sensor mismatch: max_points_per_pixel must be > 0");
  return absl::OkStatus();
}

std::vector<SensorMismatch> FindSensorMismatches(const ScanFit& fit, const SensorConfig& sensor,
                                                 const SensorMismatchOptions& options) {
  std::vector<SensorMismatch> out;
  if (options.mode == SensorMismatchMode::kOff || fit.points == 0) return out;
  if (fit.OutsideFovShare() > options.max_outside_fov_share) {
    out.push_back({"vertical_fov",
                   absl::StrFormat("%.1f%% of the scan's points lie above or below the vertical "
                                   "field of view [%.1f, %.1f] deg (at most %.1f%% allowed)",
                                   100 * fit.OutsideFovShare(), sensor.fov_down_deg,
                                   sensor.fov_up_deg, 100 * options.max_outside_fov_share)});
  }
  if (fit.BeyondRangeShare() > options.max_beyond_range_share) {
    out.push_back({"range", absl::StrFormat("%.1f%% of the scan's points lie beyond %.0f m (at "
                                            "most %.1f%% allowed)",
                                            100 * fit.BeyondRangeShare(), sensor.max_range_m,
                                            100 * options.max_beyond_range_share)});
  }
  const double per_pixel = static_cast<double>(fit.points) / sensor.pixel_count();
  if (per_pixel > options.max_points_per_pixel) {
    out.push_back({"density", absl::StrFormat("%d points for a %d x %d range image: %.2f per "
                                              "pixel (at most %.2f allowed)",
                                              fit.points, sensor.height, sensor.width, per_pixel,
                                              options.max_points_per_pixel)});
  }
  return out;
}

std::string DescribeSensorMismatches(const std::vector<SensorMismatch>& mismatches,
                                     absl::string_view model, const SensorConfig& sensor) {
  return absl::StrCat(
      "the scan does not fit model '", model, "' (sensor ", sensor.name,
      "): ", absl::StrJoin(mismatches, "; ", [](std::string* out, const SensorMismatch& m) {
        absl::StrAppend(out, m.message);
      }));
}

}  // namespace lidarcast::server
