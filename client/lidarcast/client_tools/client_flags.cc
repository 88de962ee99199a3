#include "lidarcast/client_tools/client_flags.h"

#include <utility>

#include "absl/flags/flag.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"

ABSL_FLAG(std::string, target, "localhost:50051", "Server address (host:port)");
ABSL_FLAG(std::string, tls_ca, "", "PEM CA bundle: connect with TLS, checking the server with it");
ABSL_FLAG(std::string, tls_cert, "", "PEM client certificate (mTLS)");
ABSL_FLAG(std::string, tls_key, "", "PEM key of --tls_cert");
ABSL_FLAG(std::string, tls_server_name, "", "Name to check the server certificate against");
ABSL_FLAG(std::string, auth_token_file, "",
          "File holding the bearer token to send (servers run with --auth_tokens)");
ABSL_FLAG(int, deadline_ms, 10000, "Deadline of each unary call");
ABSL_FLAG(std::string, predictor, "model",
          "model (the server's model), constant_velocity, ray_tracing or identity");
ABSL_FLAG(std::string, model, "",
          "The model of the server's repository to serve this sensor, by name (empty: by "
          "--model_for_sensor, else the server's default)");
ABSL_FLAG(std::string, model_for_sensor, "",
          "Without --model: the model for this sensor name (its SensorGeometry.name, e.g. a "
          "fitted sensor's); NOT_FOUND when the server serves none");
ABSL_FLAG(bool, send_poses, true,
          "Attach the drive's poses (poses.txt, a bag's --pose_topic) to the scans, as a vehicle's "
          "odometry would: "
          "the server's baselines and a model's prior then skip scan registration");
ABSL_FLAG(std::string, encoding, "points", "Prediction encoding: points or range (compact)");
ABSL_FLAG(std::string, gap_policy, "rewarm",
          "When scans are lost: rewarm (the window starts again) or fill (short gaps filled with "
          "the session's own predictions; the answers count the filled inputs)");
ABSL_FLAG(double, drop_rate, 0,
          "Share of scans the client drops before sending them, in bursts (--drop_burst), as a "
          "lossy link would; their sequence numbers and timestamps are skipped");
ABSL_FLAG(double, drop_burst, 2, "Mean length of a burst of dropped scans (--drop_rate)");
ABSL_FLAG(uint64_t, drop_seed, 1, "Seed of the dropped scans");

namespace lidarcast::client {

absl::StatusOr<ClientOptions> ClientOptionsFromFlags() {
  ClientOptions o;
  o.target = absl::GetFlag(FLAGS_target);
  o.deadline = std::chrono::milliseconds(std::max(1, absl::GetFlag(FLAGS_deadline_ms)));
  o.tls_server_name = absl::GetFlag(FLAGS_tls_server_name);
  for (auto [flag, out] : {std::pair{absl::GetFlag(FLAGS_tls_ca), &o.ca_pem},
                           std::pair{absl::GetFlag(FLAGS_tls_cert), &o.cert_pem},
                           std::pair{absl::GetFlag(FLAGS_tls_key), &o.key_pem}}) {
    if (flag.empty()) continue;
    LIDARCAST_ASSIGN_OR_RETURN(std::string pem, ReadPemFile(flag));
    *out = std::move(pem);
    o.tls = true;
  }
  if (const std::string path = absl::GetFlag(FLAGS_auth_token_file); !path.empty()) {
    LIDARCAST_ASSIGN_OR_RETURN(const std::string token, ReadPemFile(path));
    o.bearer_token = std::string(absl::StripAsciiWhitespace(token));
    if (o.bearer_token.empty()) return absl::InvalidArgumentError(path + " holds no token");
  }
  return o;
}

absl::StatusOr<v1::SessionOptions> SessionOptionsFromFlags() {
  v1::SessionOptions s;
  s.set_predictor(absl::GetFlag(FLAGS_predictor));
  s.set_model(absl::GetFlag(FLAGS_model));
  s.set_sensor(absl::GetFlag(FLAGS_model_for_sensor));
  const std::string encoding = absl::GetFlag(FLAGS_encoding);
  if (encoding == "points") {
    s.set_prediction_encoding(v1::PREDICTION_ENCODING_POINTS_F32);
  } else if (encoding == "range") {
    s.set_prediction_encoding(v1::PREDICTION_ENCODING_RANGE_IMAGE_U16);
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat("--encoding is points or range, not '", encoding, "'"));
  }
  const std::string gaps = absl::GetFlag(FLAGS_gap_policy);
  if (gaps == "rewarm") {
    s.set_gap_policy(v1::GAP_POLICY_REWARM);
  } else if (gaps == "fill") {
    s.set_gap_policy(v1::GAP_POLICY_FILL);
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat("--gap_policy is rewarm or fill, not '", gaps, "'"));
  }
  return s;
}

absl::StatusOr<ScanDropper> ScanDropperFromFlags(uint64_t stream) {
  const double rate = absl::GetFlag(FLAGS_drop_rate);
  const double burst = absl::GetFlag(FLAGS_drop_burst);
  if (!(rate >= 0 && rate < 1)) return absl::InvalidArgumentError("--drop_rate is in [0, 1)");
  if (!(burst >= 1)) return absl::InvalidArgumentError("--drop_burst is at least 1");
  return ScanDropper(rate, burst, absl::GetFlag(FLAGS_drop_seed) * 1000003 + stream);
}

std::vector<Pose> ScanPosesFromFlags(const RecordedDrive& drive) {
  if (!absl::GetFlag(FLAGS_send_poses) || !drive.has_poses()) return {};
  return drive.poses();
}

}  // namespace lidarcast::client
