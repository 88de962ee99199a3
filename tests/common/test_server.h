// An in-process lidarcast server on a real gRPC channel (loopback, a free port) over a small
// random-weight model, and helpers to build scans for it.
#pragma once

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>
#include <vector>

#include "lidarcast/predict/engine.h"
#include "lidarcast/server/prediction_service.h"
#include "lidarcast/v1/lidarcast.grpc.pb.h"

namespace lidarcast::testing {

class TestServer {
 public:
  // port 0: a free one. With options.repository.dir the network's versions come from that
  // model repository (loaded with Engine::Load), not the small test engine.
  explicit TestServer(server::ServiceOptions options = {}, bool with_network = true, int port = 0);
  ~TestServer();

  v1::LidarCast::Stub& stub() { return *stub_; }
  std::shared_ptr<grpc::Channel> channel() const { return channel_; }
  server::ServiceState& state() { return *state_; }
  server::ServerMetrics& metrics() { return *metrics_; }
  const Engine* engine() const { return engine_.get(); }
  const SensorConfig& sensor() const { return engine_->metadata().sensor; }
  int port() const { return port_; }
  // The value of a metric line that starts with `prefix` (e.g. `lidarcast_batch_size_count`),
  // or -1 when there is none.
  double Metric(const std::string& prefix) const;

 private:
  std::unique_ptr<Engine> engine_;
  std::unique_ptr<server::ServerMetrics> metrics_;
  std::unique_ptr<server::ServiceState> state_;
  std::unique_ptr<server::PredictionService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::LidarCast::Stub> stub_;
  int port_ = 0;
};

// The small test model's engine (16 x 128, random weights, seed fixed).
std::unique_ptr<Engine> SmallTestEngine();
// A point-cloud scan of the synthetic scene seen from `forward_m` metres along x.
v1::Scan PointScan(const SensorConfig& sensor, const std::string& sensor_id, uint64_t sequence,
                   double forward_m = 0.0);

}  // namespace lidarcast::testing
