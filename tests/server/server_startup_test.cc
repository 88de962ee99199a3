// lidarcast-server's phases at start and after: batching defaults, engine options, the model
// served at start, TLS credentials, the listeners, the token file.
#include <grpcpp/impl/codegen/service_type.h>
#include <gtest/gtest.h>

#include <fstream>

#include "lidarcast/predict/cuda_forward.h"
#include "lidarcast/server_startup/lifecycle.h"
#include "lidarcast/server_startup/listener.h"
#include "lidarcast/server_startup/startup_model.h"
#include "test_paths.h"

namespace lidarcast::server {
namespace {

TEST(ServerStartup, BatchingDefaultsFollowTheDevice) {
  const BatcherOptions cpu = BatcherOptionsFor("cpu", -1, -1, 64, 0);
  EXPECT_EQ(cpu.max_batch_size, 8);
  EXPECT_EQ(cpu.max_queue_delay_us, 0);
  EXPECT_EQ(cpu.workers, 1);
  const BatcherOptions gpu = BatcherOptionsFor("cuda:1", -1, -1, 64, 0);
  EXPECT_EQ(gpu.max_batch_size, 32);
  EXPECT_EQ(gpu.max_queue_delay_us, 1000);
  EXPECT_EQ(gpu.workers, 2);
  const BatcherOptions given = BatcherOptionsFor("cuda", 4, 0, 0, 3);
  EXPECT_EQ(given.max_batch_size, 4);
  EXPECT_EQ(given.max_queue_delay_us, 0);
  EXPECT_EQ(given.max_queue_size, 1);
  EXPECT_EQ(given.workers, 3);
}

TEST(ServerStartup, EveryBatchSizeUpToTheLargestIsWarmed) {
  ServiceOptions options;
  options.precision = "bf16";
  options.batcher = BatcherOptionsFor("cuda", 12, -1, 64, 3);
  const EngineOptions eo = EngineOptionsFor(EngineFlags{"cuda", 4, false}, options);
  EXPECT_EQ(eo.device, "cuda");
  EXPECT_EQ(eo.precision, "bf16");
  EXPECT_EQ(eo.threads, 4);
  EXPECT_FALSE(eo.cuda_graphs);
  EXPECT_EQ(eo.cuda_streams, 3);
  EXPECT_EQ(eo.max_batch_size, 12);
  const std::vector<int64_t> captured = CapturedBatchSizes(12);
  ASSERT_EQ(eo.warm_batch_sizes.size(), captured.size());
  EXPECT_EQ(eo.warm_batch_sizes.back(), captured.back());
}

TEST(ServerStartup, TheModelServedAtStart) {
  const std::string shipped =
      std::string(LIDARCAST_SOURCE_DIR) + "/models/fusion-hdl64e-64x2048.lcm";
  ServiceOptions options;
  options.model_path = shipped;
  absl::StatusOr<StartupModel> baselines = LoadStartupModel(EngineOptions{}, true, &options);
  ASSERT_TRUE(baselines.ok()) << baselines.status();
  EXPECT_EQ(baselines->engine, nullptr);
  EXPECT_FALSE(baselines->repository);
  EXPECT_EQ(baselines->metadata.sensor.name, "hdl64e");

  absl::StatusOr<StartupModel> engine = LoadStartupModel(EngineOptions{}, false, &options);
  ASSERT_TRUE(engine.ok()) << engine.status();
  ASSERT_NE(engine->engine, nullptr);
  EXPECT_EQ(options.precision, engine->engine->precision());

  options.model_path = "/nonexistent/model.lcm";
  EXPECT_FALSE(LoadStartupModel(EngineOptions{}, false, &options).ok());

  ServiceOptions repository;
  repository.repository.dir = "/nonexistent-repository";
  const absl::Status refused = LoadStartupModel(EngineOptions{}, true, &repository).status();
  EXPECT_EQ(refused.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(refused.message(), "--baselines_only serves no repository");
}

class ServerStartupFiles : public testing::TempDirTest {};

TEST_F(ServerStartupFiles, TlsNeedsACertificateAndItsKeyThatCanBeRead) {
  absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> plain = ServerCredentialsFor({});
  ASSERT_TRUE(plain.ok());
  EXPECT_NE(*plain, nullptr);
  TlsFiles cert_only;
  cert_only.cert = (dir() / "server.crt").string();
  const absl::Status no_key = ServerCredentialsFor(cert_only).status();
  EXPECT_EQ(no_key.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(no_key.message(), "TLS needs both --tls_cert and --tls_key");
  TlsFiles missing = cert_only;
  missing.key = (dir() / "server.key").string();
  EXPECT_FALSE(ServerCredentialsFor(missing).ok());  // neither file exists
}

TEST_F(ServerStartupFiles, TheTokenFileIsParsedOrRefused) {
  const std::filesystem::path path = dir() / "tokens";
  EXPECT_FALSE(ReadTokenFile(path.string()).ok());
  std::ofstream(path) << "# fleet\ncar-1 aaaaaaaaaaaaaaaaaaaaaaaa car-1/\n";
  absl::StatusOr<TokenTable> tokens = ReadTokenFile(path.string());
  ASSERT_TRUE(tokens.ok()) << tokens.status();
  EXPECT_FALSE(tokens->empty());
  std::ofstream(path) << "car-1 short car-1/\n";
  EXPECT_FALSE(ReadTokenFile(path.string()).ok());
}

TEST(ServerStartup, TheListenersBindOrSayWhyNot) {
  ServerMetrics metrics(ModelLabels{"test", "small", "cpu", "fp32", 5, 5});
  absl::StatusOr<std::unique_ptr<prometheus::Exposer>> none =
      StartMetricsEndpoint("127.0.0.1", 0, &metrics);
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(*none, nullptr);

  grpc::Service service;
  ListenerOptions listener;
  listener.address = "127.0.0.1:0";
  listener.resource_quota_mb = 64;
  std::optional<grpc::ResourceQuota> quota;
  int port = 0;
  absl::StatusOr<std::unique_ptr<grpc::Server>> server =
      StartGrpcServer(listener, grpc::InsecureServerCredentials(), &service, &quota, &port);
  ASSERT_TRUE(server.ok()) << server.status();
  EXPECT_GT(port, 0);
  EXPECT_TRUE(quota.has_value());

  // An address of no interface here (TEST-NET-1).
  ListenerOptions bad = listener;
  bad.address = "192.0.2.1:50051";
  std::optional<grpc::ResourceQuota> quota2;
  int port2 = 0;
  grpc::Service service2;
  const absl::Status refused =
      StartGrpcServer(bad, grpc::InsecureServerCredentials(), &service2, &quota2, &port2).status();
  EXPECT_EQ(refused.code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(refused.message(), "cannot listen on 192.0.2.1:50051");
  (*server)->Shutdown();
  server->reset();

  // The port gRPC held, free again: /metrics takes it, and a second endpoint on it is refused.
  absl::StatusOr<std::unique_ptr<prometheus::Exposer>> first =
      StartMetricsEndpoint("127.0.0.1", port, &metrics);
  ASSERT_TRUE(first.ok()) << first.status();
  ASSERT_NE(*first, nullptr);
  const absl::Status busy = StartMetricsEndpoint("127.0.0.1", port, &metrics).status();
  EXPECT_EQ(busy.code(), absl::StatusCode::kUnavailable);
  EXPECT_NE(busy.message().find("metrics port " + std::to_string(port)), std::string::npos);
}

}  // namespace
}  // namespace lidarcast::server
