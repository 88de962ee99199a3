#include "lidarcast/cli/sensor_flags.h"

#include <cmath>

#include "absl/flags/flag.h"
#include "absl/strings/str_join.h"
#include "lidarcast/base/status_macros.h"

ABSL_FLAG(std::string, sensor, "hdl64e",
          "Sensor: a preset (hdl64e, apollo, vlp16, vlp32c, os1-64, os1-128) or a JSON file with "
          "the fields of SensorConfig");
ABSL_FLAG(int, sensor_height, 0, "Override: range image rows (0 keeps the sensor's)");
ABSL_FLAG(int, sensor_width, 0, "Override: range image columns (0 keeps the sensor's)");
ABSL_FLAG(double, fov_up, NAN, "Override: upper edge of the vertical field of view, degrees");
ABSL_FLAG(double, fov_down, NAN, "Override: lower edge of the vertical field of view, degrees");
ABSL_FLAG(double, min_range, NAN, "Override: minimum range, metres");
ABSL_FLAG(double, max_range, NAN, "Override: maximum range, metres");

namespace lidarcast::tools {

absl::StatusOr<SensorConfig> SensorFromFlags() {
  LIDARCAST_ASSIGN_OR_RETURN(SensorConfig c, LoadSensorConfig(absl::GetFlag(FLAGS_sensor)));
  bool custom = false;
  auto override_int = [&custom](int flag, int* field) {
    if (flag != 0) *field = flag, custom = true;
  };
  auto override_double = [&custom](double flag, double* field) {
    if (!std::isnan(flag)) *field = flag, custom = true;
  };
  override_int(absl::GetFlag(FLAGS_sensor_height), &c.height);
  override_int(absl::GetFlag(FLAGS_sensor_width), &c.width);
  override_double(absl::GetFlag(FLAGS_fov_up), &c.fov_up_deg);
  override_double(absl::GetFlag(FLAGS_fov_down), &c.fov_down_deg);
  override_double(absl::GetFlag(FLAGS_min_range), &c.min_range_m);
  override_double(absl::GetFlag(FLAGS_max_range), &c.max_range_m);
  if (custom) c.name += "-custom";
  LIDARCAST_RETURN_IF_ERROR(c.Validate());
  return c;
}

}  // namespace lidarcast::tools
