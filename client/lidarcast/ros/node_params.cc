#include "lidarcast/ros/node_params.h"

#include <algorithm>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "lidarcast/base/status_macros.h"

namespace lidarcast::ros_node {
namespace {

struct ParamDoc {
  const char* name;
  std::string default_value;
  const char* meaning;
};

std::string Quoted(const std::string& s) { return "\"" + s + "\""; }

std::vector<ParamDoc> ParamDocs() {
  const NodeParams d;
  const auto number = [](double v) { return absl::StrFormat("%g", v); };
  return {
      {"target", Quoted(d.target), "the lidarcast-server's address (host:port)"},
      {"tls_ca", Quoted(d.tls_ca), "PEM CA bundle: connect with TLS, checking the server with it"},
      {"tls_cert", Quoted(d.tls_cert), "PEM client certificate (mTLS)"},
      {"tls_key", Quoted(d.tls_key), "PEM key of tls_cert"},
      {"tls_server_name", Quoted(d.tls_server_name), "name to check the certificate against"},
      {"auth_token_file", Quoted(d.auth_token_file), "file holding the bearer token to send"},
      {"sensor_id", Quoted(d.sensor_id), "the sensor's session id (empty: the cloud's frame id)"},
      {"predictor", Quoted(d.predictor),
       "model (the server's model), constant_velocity, ray_tracing or identity"},
      {"model", Quoted(d.model), "the model of the server's repository, by name"},
      {"model_for_sensor", Quoted(d.model_for_sensor), "without model: the model for this sensor"},
      {"encoding", Quoted(d.encoding), "answers as points or range (compact range images)"},
      {"gap_policy", Quoted(d.gap_policy), "lost or dropped scans: fill or rewarm"},
      {"latest_wins", d.latest_wins ? "true" : "false",
       "the server computes only the newest window of a sensor that is behind"},
      {"period_us", absl::StrCat(d.period_us), "the sensor's scan period (0: the model's)"},
      {"steps", absl::StrCat(d.steps), "step topics advertised: ~prediction/step_1 .. step_N"},
      {"max_in_flight", absl::StrCat(d.max_in_flight), "scans sent and not answered at most"},
      {"max_pending", absl::StrCat(d.max_pending),
       "scans waiting to be sent at most; beyond, the oldest is dropped"},
      {"queue_size", absl::StrCat(d.queue_size), "the cloud subscription's queue"},
      {"pose_source", Quoted(d.pose_source), "none, tf (fixed_frame) or odometry (topic odom)"},
      {"fixed_frame", Quoted(d.fixed_frame), "pose_source tf: the frame the poses are in"},
      {"tf_timeout", number(d.tf_timeout_s), "seconds a pose lookup waits for /tf"},
      {"reconnect_initial_backoff", number(d.reconnect_initial_backoff_s),
       "seconds before the first retry when the server is gone"},
      {"reconnect_max_backoff", number(d.reconnect_max_backoff_s), "the retries' longest wait"},
      {"diagnostics_period", number(d.diagnostics_period_s), "seconds between /diagnostics"},
      {"log_throttle", number(d.log_throttle_s), "seconds between repeated warnings"},
  };
}

}  // namespace

PoseSource NodeParams::poses() const {
  if (pose_source == "tf") return PoseSource::kTf;
  if (pose_source == "odometry") return PoseSource::kOdometry;
  return PoseSource::kNone;
}

absl::StatusOr<NodeParams> ReadNodeParams(const ros::NodeHandle& nh) {
  NodeParams p;
  const std::pair<const char*, std::string*> strings[] = {{"target", &p.target},
                                                          {"tls_ca", &p.tls_ca},
                                                          {"tls_cert", &p.tls_cert},
                                                          {"tls_key", &p.tls_key},
                                                          {"tls_server_name", &p.tls_server_name},
                                                          {"auth_token_file", &p.auth_token_file},
                                                          {"sensor_id", &p.sensor_id},
                                                          {"predictor", &p.predictor},
                                                          {"model", &p.model},
                                                          {"model_for_sensor", &p.model_for_sensor},
                                                          {"encoding", &p.encoding},
                                                          {"gap_policy", &p.gap_policy},
                                                          {"pose_source", &p.pose_source},
                                                          {"fixed_frame", &p.fixed_frame}};
  for (const auto& [name, value] : strings) nh.param<std::string>(name, *value, *value);
  const std::pair<const char*, int*> ints[] = {{"period_us", &p.period_us},
                                               {"steps", &p.steps},
                                               {"max_in_flight", &p.max_in_flight},
                                               {"max_pending", &p.max_pending},
                                               {"queue_size", &p.queue_size}};
  for (const auto& [name, value] : ints) nh.param<int>(name, *value, *value);
  const std::pair<const char*, double*> doubles[] = {
      {"tf_timeout", &p.tf_timeout_s},
      {"reconnect_initial_backoff", &p.reconnect_initial_backoff_s},
      {"reconnect_max_backoff", &p.reconnect_max_backoff_s},
      {"diagnostics_period", &p.diagnostics_period_s},
      {"log_throttle", &p.log_throttle_s}};
  for (const auto& [name, value] : doubles) nh.param<double>(name, *value, *value);
  nh.param<bool>("latest_wins", p.latest_wins, p.latest_wins);
  LIDARCAST_RETURN_IF_ERROR(ValidateNodeParams(p));
  return p;
}

absl::Status ValidateNodeParams(const NodeParams& p) {
  const auto bad = [](const std::string& what) { return absl::InvalidArgumentError("~" + what); };
  if (p.target.empty()) return bad("target is empty");
  if (p.encoding != "points" && p.encoding != "range") {
    return bad("encoding is points or range, not '" + p.encoding + "'");
  }
  if (p.gap_policy != "fill" && p.gap_policy != "rewarm") {
    return bad("gap_policy is fill or rewarm, not '" + p.gap_policy + "'");
  }
  if (p.pose_source != "none" && p.pose_source != "tf" && p.pose_source != "odometry") {
    return bad("pose_source is none, tf or odometry, not '" + p.pose_source + "'");
  }
  if (p.poses() == PoseSource::kTf && p.fixed_frame.empty()) {
    return bad("fixed_frame is empty with pose_source tf");
  }
  if (p.period_us != 0 && (p.period_us < 1000 || p.period_us > 10'000'000)) {
    return bad(absl::StrCat("period_us is 0 or 1000 to 10000000, not ", p.period_us));
  }
  if (p.steps < 1 || p.steps > 100) return bad(absl::StrCat("steps is 1 to 100, not ", p.steps));
  if (p.max_in_flight < 1 || p.max_in_flight > 64) {
    return bad(absl::StrCat("max_in_flight is 1 to 64, not ", p.max_in_flight));
  }
  if (p.max_pending < 1 || p.max_pending > 64) {
    return bad(absl::StrCat("max_pending is 1 to 64, not ", p.max_pending));
  }
  if (p.queue_size < 1) return bad(absl::StrCat("queue_size is at least 1, not ", p.queue_size));
  if (!(p.tf_timeout_s >= 0)) return bad("tf_timeout is at least 0");
  if (!(p.reconnect_initial_backoff_s > 0) ||
      !(p.reconnect_max_backoff_s >= p.reconnect_initial_backoff_s)) {
    return bad("reconnect_initial_backoff is over 0 and reconnect_max_backoff at least it");
  }
  if (!(p.diagnostics_period_s > 0)) return bad("diagnostics_period is over 0");
  if (!(p.log_throttle_s >= 0)) return bad("log_throttle is at least 0");
  return absl::OkStatus();
}

absl::StatusOr<client::ClientOptions> ClientOptionsFromParams(const NodeParams& p) {
  client::ClientOptions o;
  o.target = p.target;
  o.tls_server_name = p.tls_server_name;
  for (auto [path, out] : {std::pair{p.tls_ca, &o.ca_pem}, std::pair{p.tls_cert, &o.cert_pem},
                           std::pair{p.tls_key, &o.key_pem}}) {
    if (path.empty()) continue;
    LIDARCAST_ASSIGN_OR_RETURN(std::string pem, client::ReadPemFile(path));
    *out = std::move(pem);
    o.tls = true;
  }
  if (!p.auth_token_file.empty()) {
    LIDARCAST_ASSIGN_OR_RETURN(const std::string token, client::ReadPemFile(p.auth_token_file));
    o.bearer_token = std::string(absl::StripAsciiWhitespace(token));
    if (o.bearer_token.empty()) {
      return absl::InvalidArgumentError(p.auth_token_file + " holds no token");
    }
  }
  // A node retries itself, with its own backoff, and never waits long in a call.
  o.max_attempts = 1;
  o.deadline = std::chrono::milliseconds(2000);
  o.max_reconnect_backoff = std::chrono::milliseconds(
      static_cast<int64_t>(std::max(1.0, p.reconnect_max_backoff_s * 1000)));
  return o;
}

v1::SessionOptions SessionOptionsFromParams(const NodeParams& p) {
  v1::SessionOptions s;
  s.set_predictor(p.predictor);
  s.set_model(p.model);
  s.set_sensor(p.model_for_sensor);
  s.set_prediction_encoding(p.encoding == "range" ? v1::PREDICTION_ENCODING_RANGE_IMAGE_U16
                                                  : v1::PREDICTION_ENCODING_POINTS_F32);
  s.set_gap_policy(p.gap_policy == "rewarm" ? v1::GAP_POLICY_REWARM : v1::GAP_POLICY_FILL);
  s.set_latest_wins(p.latest_wins);
  s.set_period_us(p.period_us);
  return s;
}

std::string ParameterHelp() {
  std::string out;
  for (const ParamDoc& d : ParamDocs()) {
    absl::StrAppendFormat(&out, "  ~%-26s %-18s %s\n", d.name, d.default_value, d.meaning);
  }
  return out;
}

}  // namespace lidarcast::ros_node
