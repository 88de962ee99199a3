#include "lidarcast/server/scan_codec.h"

#include <algorithm>
#include <climits>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/io/wire_format.h"

namespace lidarcast::server {
namespace {

// Poses are in a local map frame: 10 km from its origin is beyond any drive a session sees.
constexpr double kMaxPoseTranslationM = 10000.0;

bool SensorIdChar(char c) {
  return absl::ascii_isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == ':' ||
         c == '/' || c == '-';
}

absl::StatusOr<Pose> DecodePose(const v1::Pose& pose) {
  if (pose.matrix_size() != 12) {
    return absl::InvalidArgumentError(
        absl::StrCat("a pose has 12 numbers (3 x 4, row-major), not ", pose.matrix_size()));
  }
  Pose p = Pose::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) {
      const double v = pose.matrix(4 * r + c);
      if (!std::isfinite(v)) return absl::InvalidArgumentError("the pose is not finite");
      p.matrix()(r, c) = v;
    }
  }
  const double det = p.linear().determinant();
  const double orthogonality =
      (p.linear().transpose() * p.linear() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (std::abs(det - 1.0) > 1e-3 || orthogonality > 1e-3) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the pose's rotation is not a rotation (determinant ", det, ", largest entry of R^T R - I ",
        orthogonality, "; both must be within 1e-3)"));
  }
  if (p.translation().norm() > kMaxPoseTranslationM) {
    return absl::InvalidArgumentError(absl::StrCat("the pose's translation is ",
                                                   p.translation().norm(), " m long, more than ",
                                                   kMaxPoseTranslationM, " m"));
  }
  return p;
}

// fit, unless null: the points measured against the projector's sensor.
absl::StatusOr<std::vector<float>> ProjectPoints(absl::string_view data, bool with_intensity,
                                                 const RangeProjector& projector, size_t max_points,
                                                 int64_t* count, ScanFit* fit) {
  LIDARCAST_ASSIGN_OR_RETURN(PointCloud cloud, DecodePoints(data, with_intensity, max_points));
  *count = static_cast<int64_t>(cloud.size());
  if (fit != nullptr) *fit = MeasureScanFit(cloud, projector.config());
  ProjectionOptions options;
  options.with_attributes = false;
  RangeImage image = projector.Project(cloud, options);
  return std::move(image.range);
}

}  // namespace

absl::Status ValidateSensorId(const std::string& sensor_id) {
  if (sensor_id.empty()) return absl::InvalidArgumentError("the scan has no sensor_id");
  if (sensor_id.size() > kMaxSensorIdLength) {
    return absl::InvalidArgumentError(absl::StrCat("sensor_id has ", sensor_id.size(),
                                                   " characters, more than ", kMaxSensorIdLength));
  }
  for (char c : sensor_id) {
    if (!SensorIdChar(c)) {
      return absl::InvalidArgumentError(
          "sensor_id may hold only letters, digits and the characters . _ : / -");
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<DecodedScan> DecodeScan(const v1::Scan& scan, const RangeProjector& projector,
                                       size_t max_points, bool measure_fit) {
  LIDARCAST_RETURN_IF_ERROR(ValidateSensorId(scan.sensor_id()));
  DecodedScan out;
  const int pixels = projector.height() * projector.width();
  absl::StatusOr<std::vector<float>> ranges;
  switch (scan.encoding()) {
    case v1::SCAN_ENCODING_POINTS_XYZ_F32:
    case v1::SCAN_ENCODING_POINTS_XYZI_F32:
      ranges = ProjectPoints(scan.data(), scan.encoding() == v1::SCAN_ENCODING_POINTS_XYZI_F32,
                             projector, max_points, &out.points, measure_fit ? &out.fit : nullptr);
      break;
    case v1::SCAN_ENCODING_RANGE_IMAGE_U16:
      ranges = DecodeRangeImageU16(scan.data(), pixels);
      break;
    case v1::SCAN_ENCODING_RANGE_IMAGE_F32:
      ranges = DecodeRangeImageF32(scan.data(), pixels);
      break;
    case v1::SCAN_ENCODING_UNSPECIFIED:
      return absl::InvalidArgumentError("the scan's encoding is not set");
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("unknown scan encoding ", static_cast<int>(scan.encoding())));
  }
  LIDARCAST_ASSIGN_OR_RETURN(out.ranges, std::move(ranges));
  // Every path (stream, PredictNext, Predict) sees ranges in the sessions' 2 mm steps, so the
  // same scans give the same prediction whichever RPC carries them (windows with poses; without,
  // a session places its scans by its own odometry, a unary Predict by registering the window).
  for (float& r : out.ranges) r = DequantizeRange(QuantizeRange(r));
  if (scan.has_pose()) {
    LIDARCAST_ASSIGN_OR_RETURN(out.pose, DecodePose(scan.pose()));
  }
  return out;
}

std::string PredictorName(const std::string& requested) {
  return requested.empty() || requested == "tcnet" ? "model" : requested;
}

absl::StatusOr<v1::PredictionEncoding> ResolveEncoding(int requested) {
  switch (requested) {
    case v1::PREDICTION_ENCODING_UNSPECIFIED:
    case v1::PREDICTION_ENCODING_POINTS_F32:
      return v1::PREDICTION_ENCODING_POINTS_F32;
    case v1::PREDICTION_ENCODING_RANGE_IMAGE_U16:
      return v1::PREDICTION_ENCODING_RANGE_IMAGE_U16;
    default:
      return absl::InvalidArgumentError(absl::StrCat("unknown prediction encoding ", requested));
  }
}

void FillWarmingUp(uint64_t sequence, const AcceptedScan& accepted, v1::WarmingUp* out) {
  out->set_sequence(sequence);
  out->set_scans_needed(accepted.scans_needed);
  if (accepted.window_restarted) {
    out->set_missing_scans(
        static_cast<int32_t>(std::min<int64_t>(accepted.missing_scans, INT32_MAX)));
    out->set_gap(accepted.gap);
  }
}

void EncodePrediction(const PredictorOutput& output, const ScanMeta& meta,
                      const std::string& predictor, v1::PredictionEncoding encoding,
                      const RangeProjector& projector, float mask_threshold, v1::Prediction* out) {
  out->set_sensor_id(meta.sensor_id);
  out->set_sequence(meta.sequence);
  out->set_timestamp_us(meta.timestamp_us);
  out->set_period_us(meta.period_us);
  out->set_filled_inputs(meta.filled_inputs);
  for (const SensorMismatch& m : meta.sensor_mismatch) {
    v1::SensorMismatch* w = out->add_sensor_mismatch();
    w->set_reason(m.reason);
    w->set_message(m.message);
  }
  out->set_predictor(predictor);
  out->set_encoding(encoding);
  ReprojectionOptions ro;
  ro.mask_threshold = mask_threshold;
  for (size_t f = 0; f < output.ranges.size(); ++f) {
    v1::PredictedFrame* frame = out->add_frames();
    frame->set_step(static_cast<int>(f) + 1);
    frame->set_timestamp_us(meta.timestamp_us + static_cast<int64_t>(f + 1) * meta.period_us);
    if (encoding == v1::PREDICTION_ENCODING_RANGE_IMAGE_U16) {
      const std::vector<uint16_t> codes =
          QuantizeRanges(output.ranges[f], output.mask_prob[f], mask_threshold);
      frame->set_point_count(static_cast<uint32_t>(
          std::count_if(codes.begin(), codes.end(), [](uint16_t c) { return c != 0; })));
      frame->set_data(EncodeRangeImageU16(codes));
    } else {
      const PointCloud cloud = projector.Reproject(output.ranges[f], output.mask_prob[f], ro);
      frame->set_point_count(static_cast<uint32_t>(cloud.size()));
      frame->set_data(EncodePoints(cloud.points));
    }
  }
}

}  // namespace lidarcast::server
