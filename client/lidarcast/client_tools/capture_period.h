// The period between a sensor's scans that the tools stamp their scans with.
#pragma once

#include <cstdint>

#include "lidarcast/v1/lidarcast.pb.h"

namespace lidarcast::client {

// The session's period, else the model's, else 100 ms (10 Hz), in microseconds.
int64_t CapturePeriodUs(const v1::SessionOptions& session, const v1::ModelInfo& info);

}  // namespace lidarcast::client
