// Client messages to what the sessions hold and predictions back to messages: validation and
// decoding of scans (points projected into the model's range image), and the encoding of
// predicted frames as points or compact range images.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/geometry/pose.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/geometry/scan_fit.h"
#include "lidarcast/predict/predictor.h"
#include "lidarcast/server/sensor_mismatch.h"
#include "lidarcast/server/sensor_session.h"
#include "lidarcast/v1/lidarcast.pb.h"

namespace lidarcast::server {

inline constexpr int kMaxSensorIdLength = 128;

struct DecodedScan {
  std::vector<float> ranges;  // the model's H * W in the wire's 2 mm steps, -1 invalid
  std::optional<Pose> pose;
  int64_t points = 0;                      // points in the scan (0 for range-image encodings)
  ScanFit fit;                             // against the model's sensor (points encodings only)
  std::vector<SensorMismatch> mismatches;  // filled by the caller's judgement of fit
};

absl::Status ValidateSensorId(const std::string& sensor_id);
// measure_fit: also measure the points against the projector's sensor (DecodedScan::fit).
absl::StatusOr<DecodedScan> DecodeScan(const v1::Scan& scan, const RangeProjector& projector,
                                       size_t max_points, bool measure_fit = true);
// "", "model" and "tcnet" are the model's network ("model"); the others must be served (checked by
// the caller).
std::string PredictorName(const std::string& requested);
// The encoding to answer with: UNSPECIFIED means points; unknown values are rejected.
absl::StatusOr<v1::PredictionEncoding> ResolveEncoding(int requested);

struct ScanMeta {
  std::string sensor_id;
  uint64_t sequence = 0;
  int64_t timestamp_us = 0;
  int64_t period_us = 100000;  // the session's: predicted frames are this far apart
  int filled_inputs = 0;       // scans of the window that stood in for lost ones
  std::vector<SensorMismatch> sensor_mismatch;  // of the answered scan
};

// The answer to an accepted scan whose window is not complete yet (and the gap that restarted
// it, if one did).
void FillWarmingUp(uint64_t sequence, const AcceptedScan& accepted, v1::WarmingUp* out);

// Fills `out` with the F frames of `output`, masked at `mask_threshold`.
void EncodePrediction(const PredictorOutput& output, const ScanMeta& meta,
                      const std::string& predictor, v1::PredictionEncoding encoding,
                      const RangeProjector& projector, float mask_threshold, v1::Prediction* out);

}  // namespace lidarcast::server
