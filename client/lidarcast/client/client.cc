#include "lidarcast/client/client.h"

#include <random>
#include <thread>

#include "absl/strings/str_cat.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "lidarcast/base/file_util.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/io/wire_format.h"
#include "lidarcast/rpc/grpc_status.h"

namespace lidarcast::client {
namespace {

std::shared_ptr<grpc::ChannelCredentials> Credentials(const ClientOptions& o) {
  if (!o.tls && o.ca_pem.empty()) return grpc::InsecureChannelCredentials();
  grpc::SslCredentialsOptions ssl;
  ssl.pem_root_certs = o.ca_pem;
  ssl.pem_cert_chain = o.cert_pem;
  ssl.pem_private_key = o.key_pem;
  return grpc::SslCredentials(ssl);
}

}  // namespace

absl::StatusOr<std::string> ReadPemFile(const std::string& path) { return ReadFileBytes(path); }

absl::StatusOr<std::unique_ptr<Client>> Client::Connect(const ClientOptions& options) {
  if (options.target.empty()) return absl::InvalidArgumentError("no server address given");
  if (options.cert_pem.empty() != options.key_pem.empty()) {
    return absl::InvalidArgumentError("mTLS needs both a client certificate and its key");
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(options.max_message_bytes);
  args.SetMaxSendMessageSize(options.max_message_bytes);
  if (!options.tls_server_name.empty()) {
    args.SetSslTargetNameOverride(options.tls_server_name);
  }
  if (options.keepalive_time.count() > 0) {
    args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, static_cast<int>(options.keepalive_time.count()));
    args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS,
                static_cast<int>(std::max<int64_t>(1, options.keepalive_timeout.count())));
    args.SetInt(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 0);
  }
  if (options.max_reconnect_backoff.count() > 0) {
    const int backoff_ms = static_cast<int>(options.max_reconnect_backoff.count());
    args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, backoff_ms);
    args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, std::min(backoff_ms, 1000));
  }
  auto channel = grpc::CreateCustomChannel(options.target, Credentials(options), args);
  return std::unique_ptr<Client>(new Client(options, std::move(channel)));
}

Client::Client(ClientOptions options, std::shared_ptr<grpc::Channel> channel)
    : options_(std::move(options)),
      channel_(std::move(channel)),
      stub_(v1::LidarCast::NewStub(channel_)) {}

void Client::PrepareContext(grpc::ClientContext* context, const std::string& sensor_id) const {
  context->set_deadline(std::chrono::system_clock::now() + options_.deadline);
  if (!sensor_id.empty()) context->AddMetadata(kSensorIdHeader, sensor_id);
  if (!options_.bearer_token.empty()) {
    context->AddMetadata("authorization", "Bearer " + options_.bearer_token);
  }
}

std::chrono::milliseconds Jittered(std::chrono::milliseconds backoff) {
  // Full spread between half and one and a half times: clients that failed together do not
  // retry together.
  thread_local std::mt19937_64 rng(std::random_device{}());
  std::uniform_real_distribution<double> factor(0.5, 1.5);
  return std::chrono::milliseconds(static_cast<int64_t>(backoff.count() * factor(rng)));
}

template <typename Call>
grpc::Status Client::WithRetries(const std::string& sensor_id, Call call) {
  std::chrono::milliseconds backoff = options_.initial_backoff;
  grpc::Status status;
  for (int attempt = 1; attempt <= std::max(1, options_.max_attempts); ++attempt) {
    grpc::ClientContext context;
    PrepareContext(&context, sensor_id);
    status = call(&context);
    if (status.error_code() != grpc::StatusCode::UNAVAILABLE) {
      if (attempt > 1 && status.error_code() == grpc::StatusCode::ALREADY_EXISTS) {
        // Only PredictNext answers so: the earlier try was accepted, its answer was lost.
        return grpc::Status(grpc::StatusCode::ALREADY_EXISTS,
                            "the scan was accepted by an earlier try whose answer was lost (" +
                                status.error_message() + "); send the next scan");
      }
      return status;
    }
    if (attempt < options_.max_attempts) {
      std::this_thread::sleep_for(Jittered(backoff));
      backoff = std::min(options_.max_backoff, backoff * 2);
    }
  }
  return status;
}

absl::Status Client::WaitForReady(std::chrono::milliseconds timeout) {
  if (channel_->WaitForConnected(std::chrono::system_clock::now() + timeout)) {
    return absl::OkStatus();
  }
  return absl::UnavailableError(
      absl::StrCat("no connection to ", options_.target, " within ", timeout.count(), " ms"));
}

absl::Status Client::CheckHealth() {
  auto health = grpc::health::v1::Health::NewStub(channel_);
  grpc::health::v1::HealthCheckResponse response;
  grpc::Status s = WithRetries("", [&](grpc::ClientContext* c) {
    return health->Check(c, grpc::health::v1::HealthCheckRequest(), &response);
  });
  if (!s.ok()) return rpc::FromGrpcStatus(s);
  if (response.status() != grpc::health::v1::HealthCheckResponse::SERVING) {
    return absl::UnavailableError(
        absl::StrCat("the server is ",
                     grpc::health::v1::HealthCheckResponse::ServingStatus_Name(response.status())));
  }
  return absl::OkStatus();
}

absl::StatusOr<v1::ModelInfo> Client::GetModelInfo() {
  v1::ModelInfo info;
  grpc::Status s = WithRetries("", [&](grpc::ClientContext* c) {
    return stub_->GetModelInfo(c, v1::GetModelInfoRequest(), &info);
  });
  if (!s.ok()) return rpc::FromGrpcStatus(s);
  return info;
}

absl::StatusOr<v1::PredictNextResponse> Client::PredictNext(const v1::PredictNextRequest& request) {
  v1::PredictNextResponse response;
  grpc::Status s = WithRetries(request.scan().sensor_id(), [&](grpc::ClientContext* c) {
    return stub_->PredictNext(c, request, &response);
  });
  if (!s.ok()) return rpc::FromGrpcStatus(s);
  return response;
}

absl::StatusOr<v1::Prediction> Client::Predict(const v1::PredictRequest& request) {
  v1::PredictResponse response;
  const std::string id = request.scans_size() > 0 ? request.scans(0).sensor_id() : "";
  grpc::Status s = WithRetries(
      id, [&](grpc::ClientContext* c) { return stub_->Predict(c, request, &response); });
  if (!s.ok()) return rpc::FromGrpcStatus(s);
  return response.prediction();
}

absl::Status Client::CloseSession(const std::string& sensor_id) {
  v1::CloseSessionRequest request;
  request.set_sensor_id(sensor_id);
  v1::CloseSessionResponse response;
  return rpc::FromGrpcStatus(WithRetries(sensor_id, [&](grpc::ClientContext* c) {
    return stub_->CloseSession(c, request, &response);
  }));
}

namespace {

SensorConfig SensorFromGeometry(const v1::SensorGeometry& g) {
  SensorConfig sensor;
  sensor.name = g.name();
  sensor.height = g.height();
  sensor.width = g.width();
  sensor.fov_up_deg = g.fov_up_deg();
  sensor.fov_down_deg = g.fov_down_deg();
  sensor.min_range_m = g.min_range_m();
  sensor.max_range_m = g.max_range_m();
  return sensor;
}

}  // namespace

SensorConfig SensorFromModelInfo(const v1::ModelInfo& model) {
  return SensorFromGeometry(model.sensor());
}

SensorConfig SensorOfAnswer(const v1::Prediction& prediction, const v1::ModelInfo& model) {
  for (const v1::ModelVersionStatus& v : model.versions()) {
    if (!prediction.model().empty() && v.name() == prediction.model() && v.has_sensor()) {
      return SensorFromGeometry(v.sensor());
    }
  }
  return SensorFromModelInfo(model);
}

absl::StatusOr<std::vector<PointCloud>> PredictionClouds(const v1::Prediction& prediction,
                                                         const v1::ModelInfo& model) {
  std::vector<PointCloud> clouds;
  if (prediction.encoding() == v1::PREDICTION_ENCODING_RANGE_IMAGE_U16) {
    const SensorConfig sensor = SensorOfAnswer(prediction, model);
    LIDARCAST_ASSIGN_OR_RETURN(RangeProjector projector, RangeProjector::Create(sensor));
    for (const auto& frame : prediction.frames()) {
      LIDARCAST_ASSIGN_OR_RETURN(std::vector<float> range,
                                 DecodeRangeImageU16(frame.data(), sensor.height * sensor.width));
      clouds.push_back(projector.Reproject(range));
    }
    return clouds;
  }
  for (const auto& frame : prediction.frames()) {
    absl::StatusOr<PointCloud> cloud = DecodePoints(frame.data(), false, frame.data().size());
    if (!cloud.ok() && frame.data().empty()) {
      clouds.emplace_back();  // a step with no predicted point
      continue;
    }
    LIDARCAST_ASSIGN_OR_RETURN(PointCloud decoded, std::move(cloud));
    clouds.push_back(std::move(decoded));
  }
  return clouds;
}

v1::Scan MakeScan(const std::string& sensor_id, uint64_t sequence, int64_t timestamp_us,
                  const PointCloud& cloud) {
  v1::Scan scan;
  scan.set_sensor_id(sensor_id);
  scan.set_sequence(sequence);
  scan.set_timestamp_us(timestamp_us);
  const bool xyzi = cloud.has_intensity();
  scan.set_encoding(xyzi ? v1::SCAN_ENCODING_POINTS_XYZI_F32 : v1::SCAN_ENCODING_POINTS_XYZ_F32);
  scan.set_data(EncodePoints(cloud, xyzi));
  return scan;
}

void SetScanPose(const Pose& pose, v1::Scan* scan) {
  v1::Pose* out = scan->mutable_pose();
  out->clear_matrix();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) out->add_matrix(pose.matrix()(r, c));
  }
}

}  // namespace lidarcast::client
