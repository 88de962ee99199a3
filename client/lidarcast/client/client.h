// The lidarcast C++ client: one channel to a server (plain or TLS/mTLS), the unary calls with
// deadlines and retries with exponential backoff on UNAVAILABLE, health checks, and the decoding
// of predictions into point clouds.
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/geometry/point_cloud.h"
#include "lidarcast/geometry/pose.h"
#include "lidarcast/geometry/sensor_config.h"
#include "lidarcast/rpc/call_metadata.h"
#include "lidarcast/v1/lidarcast.grpc.pb.h"

namespace lidarcast::client {

// The retry delay with a random spread (half to one and a half times).
std::chrono::milliseconds Jittered(std::chrono::milliseconds backoff);

struct ClientOptions {
  std::string target = "localhost:50051";
  // TLS when ca_pem or tls is set; mTLS when cert_pem and key_pem are set too (PEM contents).
  bool tls = false;
  std::string ca_pem, cert_pem, key_pem;
  std::string tls_server_name;  // override of the name checked against the certificate
  std::string bearer_token;     // sent as `authorization: Bearer ...` when set
  int max_message_bytes = 32 << 20;
  std::chrono::milliseconds deadline{10000};  // per unary call
  int max_attempts = 4;                       // unary calls, on UNAVAILABLE
  std::chrono::milliseconds initial_backoff{100};
  std::chrono::milliseconds max_backoff{2000};
  // HTTP/2 pings while calls are open, so that a dead connection (a peer gone without closing,
  // a NAT that forgot it) fails its streams within keepalive_time + keepalive_timeout instead of
  // hanging; 0: off. lidarcast-server accepts pings 10 s apart or more.
  std::chrono::milliseconds keepalive_time{30000};
  std::chrono::milliseconds keepalive_timeout{10000};
  // The longest wait of the channel between attempts to reach a server that is gone; 0: gRPC's
  // (120 s). A client that must notice a restarted server within seconds sets a few seconds.
  std::chrono::milliseconds max_reconnect_backoff{0};
};

// Reads a PEM file into a string (for ClientOptions).
absl::StatusOr<std::string> ReadPemFile(const std::string& path);

class Client {
 public:
  static absl::StatusOr<std::unique_ptr<Client>> Connect(const ClientOptions& options);

  const ClientOptions& options() const { return options_; }
  v1::LidarCast::Stub& stub() { return *stub_; }
  std::shared_ptr<grpc::Channel> channel() const { return channel_; }

  // Waits until the channel is connected or the timeout passes.
  absl::Status WaitForReady(std::chrono::milliseconds timeout);
  // grpc.health.v1 Check of the whole server: OK when SERVING.
  absl::Status CheckHealth();
  absl::StatusOr<v1::ModelInfo> GetModelInfo();
  // Retried on UNAVAILABLE like the other calls. PredictNext is not idempotent: when a retry is
  // refused as a duplicate (ALREADY_EXISTS), the first try reached the session and only its answer
  // was lost, so this returns ALREADY_EXISTS saying so; the session is intact, send the next scan.
  absl::StatusOr<v1::PredictNextResponse> PredictNext(const v1::PredictNextRequest& request);
  absl::StatusOr<v1::Prediction> Predict(const v1::PredictRequest& request);
  absl::Status CloseSession(const std::string& sensor_id);

  // Sets the call's deadline and the sensor-id header proxies route by ("x-sensor-id").
  void PrepareContext(grpc::ClientContext* context, const std::string& sensor_id = "") const;

 private:
  Client(ClientOptions options, std::shared_ptr<grpc::Channel> channel);
  template <typename Call>
  grpc::Status WithRetries(const std::string& sensor_id, Call call);

  ClientOptions options_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::LidarCast::Stub> stub_;
};

// The metadata header that carries the sensor id on every call (for consistent-hash routing).
using v1::kSensorIdHeader;

// The sensor geometry a ModelInfo describes.
SensorConfig SensorFromModelInfo(const v1::ModelInfo& model);
// The sensor of the model that made an answer (Prediction.model among ModelInfo's versions: a
// server that serves models of several sensors), else the default model's.
SensorConfig SensorOfAnswer(const v1::Prediction& prediction, const v1::ModelInfo& model);

// The predicted clouds of a Prediction, one per step: packed points as they are, compact range
// images re-projected with the model's sensor geometry from ModelInfo.
absl::StatusOr<std::vector<PointCloud>> PredictionClouds(const v1::Prediction& prediction,
                                                         const v1::ModelInfo& model);

// A scan message from a point cloud (xyz, or xyzi when the cloud has intensities).
v1::Scan MakeScan(const std::string& sensor_id, uint64_t sequence, int64_t timestamp_us,
                  const PointCloud& cloud);

// Attaches the sensor's pose (sensor frame to world, e.g. from odometry) to a scan: with poses on
// every scan of a window the server's baselines, and a model's prior, skip scan registration.
void SetScanPose(const Pose& pose, v1::Scan* scan);

}  // namespace lidarcast::client
