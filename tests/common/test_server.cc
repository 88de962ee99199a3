#include "test_server.h"

#include <gtest/gtest.h>

#include <sstream>

#include "lidarcast/io/wire_format.h"
#include "model_test_util.h"
#include "synthetic_scan.h"

namespace lidarcast::testing {

std::unique_ptr<Engine> SmallTestEngine() {
  LoadedModel model;
  model.metadata = SmallMetadata();
  model.net = TCNet(model.metadata.network);
  RandomizeNet(model.net, 7);
  absl::StatusOr<std::unique_ptr<Engine>> engine = Engine::FromModel(std::move(model));
  EXPECT_TRUE(engine.ok()) << engine.status();
  return std::move(*engine);
}

TestServer::TestServer(server::ServiceOptions options, bool with_network, int port)
    : engine_(SmallTestEngine()), port_(port) {
  const ModelMetadata& m = engine_->metadata();
  metrics_ = std::make_unique<server::ServerMetrics>(server::ModelLabels{
      "test", m.sensor.name, "cpu", "fp32", m.network.past_frames, m.network.future_frames()});
  absl::StatusOr<std::unique_ptr<server::ServiceState>> state;
  if (!options.repository.dir.empty()) {
    absl::StatusOr<ModelMetadata> peeked = server::PeekRepositoryMetadata(options.repository);
    EXPECT_TRUE(peeked.ok()) << peeked.status();
    state =
        server::ServiceState::Create(options, nullptr, peeked.ok() ? *peeked : m, metrics_.get(),
                                     [](const std::string& path) { return Engine::Load(path); });
  } else {
    state = server::ServiceState::Create(options, with_network ? engine_.get() : nullptr, m,
                                         metrics_.get());
  }
  EXPECT_TRUE(state.ok()) << state.status();
  state_ = std::move(*state);
  service_ = std::make_unique<server::PredictionService>(state_.get());
  grpc::ServerBuilder builder;
  builder.AddListeningPort("127.0.0.1:" + std::to_string(port), grpc::InsecureServerCredentials(),
                           &port_);
  builder.RegisterService(service_.get());
  server_ = builder.BuildAndStart();
  channel_ =
      grpc::CreateChannel("127.0.0.1:" + std::to_string(port_), grpc::InsecureChannelCredentials());
  stub_ = v1::LidarCast::NewStub(channel_);
}

TestServer::~TestServer() {
  server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(5));
  state_->batcher().Stop();
}

double TestServer::Metric(const std::string& prefix) const {
  std::istringstream text(metrics_->Serialize());
  std::string line;
  while (std::getline(text, line)) {
    if (line.rfind(prefix, 0) == 0 && line.size() > prefix.size() &&
        (line[prefix.size()] == ' ' || line[prefix.size()] == '{')) {
      return std::stod(line.substr(line.rfind(' ') + 1));
    }
  }
  return -1;
}

v1::Scan PointScan(const SensorConfig& sensor, const std::string& sensor_id, uint64_t sequence,
                   double forward_m) {
  SyntheticScanOptions o;
  o.azimuth_steps = 400;
  o.seed = sequence + 1;
  PointCloud cloud = SyntheticScan(sensor, o);
  for (auto& p : cloud.points) p.x() -= static_cast<float>(forward_m);
  v1::Scan scan;
  scan.set_sensor_id(sensor_id);
  scan.set_sequence(sequence);
  scan.set_timestamp_us(static_cast<int64_t>(sequence) * 100000);
  scan.set_encoding(v1::SCAN_ENCODING_POINTS_XYZ_F32);
  scan.set_data(EncodePoints(cloud, false));
  return scan;
}

}  // namespace lidarcast::testing
