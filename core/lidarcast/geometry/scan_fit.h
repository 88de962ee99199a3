// How well a scan fits a sensor's geometry: how many of its points that sensor could not have
// measured (above or below its vertical field of view, beyond its range) and how many points it
// has against the sensor's range-image pixels. Scans of another sensor (more beams, a wider field
// of view, a longer range) show here long before their predictions look wrong.
#pragma once

#include <cstdint>

#include "lidarcast/geometry/point_cloud.h"
#include "lidarcast/geometry/sensor_config.h"

namespace lidarcast {

struct ScanFit {
  int64_t points = 0;        // finite and not at the origin
  int64_t outside_fov = 0;   // above or below the vertical field of view, beyond the tolerance
  int64_t beyond_range = 0;  // farther than the sensor's maximum range
  double OutsideFovShare() const;
  double BeyondRangeShare() const;
};

// tolerance_deg: how far beyond the field of view's edges a point still counts as inside (the
// beams' spread, a tilted mount).
ScanFit MeasureScanFit(const PointCloud& cloud, const SensorConfig& sensor,
                       double tolerance_deg = 1.0);

}  // namespace lidarcast
