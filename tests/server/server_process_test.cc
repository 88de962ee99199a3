// The real lidarcast-server binary as a process: health, metrics endpoint and the SIGTERM drain.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <thread>

#include "../common/test_paths.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "lidarcast/model_file.h"
#include "model_test_util.h"
#include "test_server.h"

namespace lidarcast {
namespace {

using Stream = grpc::ClientReaderWriter<v1::StreamPredictRequest, v1::StreamPredictResponse>;

int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  socklen_t len = sizeof addr;
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  close(fd);
  return ntohs(addr.sin_port);
}

// posix_spawn rather than fork: no fork handlers run in this gRPC-using process.
pid_t Spawn(const std::vector<std::string>& args, const std::string& stderr_path) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 2, stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&actions);
  return pid;
}

class ServerProcess : public testing::TempDirTest {
 protected:
  void StartServer(const std::vector<std::string>& extra = {}) {
    const std::string model = (dir() / "small.lcm").string();
    LoadedModel m;
    m.metadata = testing::SmallMetadata();
    m.net = TCNet(m.metadata.network);
    testing::RandomizeNet(m.net, 3);
    ASSERT_TRUE(SaveModel(model, m.metadata, m.net).ok());
    port_ = FreePort();
    metrics_port_ = FreePort();
    std::vector<std::string> args = {LIDARCAST_SERVER_BINARY,
                                     "--model=" + model,
                                     "--address=127.0.0.1:" + std::to_string(port_),
                                     "--metrics_address=127.0.0.1",
                                     "--metrics_port=" + std::to_string(metrics_port_),
                                     "--threads=1",
                                     "--drain_grace_s=20"};
    args.insert(args.end(), extra.begin(), extra.end());
    log_ = (dir() / "server.log").string();
    pid_ = Spawn(args, log_);
    ASSERT_GT(pid_, 0);
    channel_ = grpc::CreateChannel("127.0.0.1:" + std::to_string(port_),
                                   grpc::InsecureChannelCredentials());
    ASSERT_TRUE(
        channel_->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(60)))
        << Log();
  }
  void TearDown() override {
    if (pid_ > 0 && waitpid(pid_, nullptr, WNOHANG) == 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    TempDirTest::TearDown();
  }
  std::string Log() const {
    std::ifstream in(log_);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  int WaitExit(int seconds) {
    for (int i = 0; i < seconds * 20; ++i) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return -1;
  }
  grpc::health::v1::HealthCheckResponse::ServingStatus Health() {
    auto stub = grpc::health::v1::Health::NewStub(channel_);
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    grpc::health::v1::HealthCheckResponse r;
    grpc::Status st = stub->Check(&ctx, {}, &r);
    return st.ok() ? r.status() : grpc::health::v1::HealthCheckResponse::UNKNOWN;
  }

  pid_t pid_ = -1;
  int port_ = 0, metrics_port_ = 0;
  std::string log_;
  std::shared_ptr<grpc::Channel> channel_;
};

TEST_F(ServerProcess, ServesHealthAndDrainsInFlightStreamsOnSigterm) {
  StartServer();
  EXPECT_EQ(Health(), grpc::health::v1::HealthCheckResponse::SERVING);
  auto stub = v1::LidarCast::NewStub(channel_);
  grpc::ClientContext ctx;
  std::unique_ptr<Stream> stream = stub->StreamPredict(&ctx);
  const SensorConfig sensor = testing::SmallMetadata().sensor;
  for (int i = 0; i < 6; ++i) {
    v1::StreamPredictRequest req;
    *req.mutable_scan() = testing::PointScan(sensor, "car-1", i + 1, 0.3 * i);
    ASSERT_TRUE(stream->Write(req));
  }
  ASSERT_EQ(kill(pid_, SIGTERM), 0);
  // Everything sent before the signal is still answered, then the client ends the stream.
  v1::StreamPredictResponse r;
  int answers = 0, predictions = 0;
  while (answers < 6 && stream->Read(&r)) {
    ++answers;
    predictions += r.has_prediction();
  }
  EXPECT_EQ(answers, 6);
  EXPECT_EQ(predictions, 2);
  stream->WritesDone();
  EXPECT_TRUE(stream->Finish().ok());
  EXPECT_EQ(WaitExit(30), 0) << Log();
  const std::string log = Log();
  EXPECT_NE(log.find("\"event\":\"draining\""), std::string::npos) << log;
  EXPECT_NE(log.find("\"event\":\"stopped\""), std::string::npos) << log;
  EXPECT_NE(log.find("\"sensor_id\":\"car-1\""), std::string::npos) << log;
}

TEST_F(ServerProcess, RefusesToStartOnAMissingModelWithAClearMessage) {
  const std::vector<std::string> args = {LIDARCAST_SERVER_BINARY, "--model=/nonexistent.lcm",
                                         "--metrics_port=0"};
  log_ = (dir() / "server.log").string();
  pid_ = Spawn(args, log_);
  ASSERT_GT(pid_, 0);
  EXPECT_EQ(WaitExit(30), 1);
  EXPECT_NE(Log().find("nonexistent.lcm"), std::string::npos) << Log();
}

TEST_F(ServerProcess, WithAuthTokensServesOnlyCallersWithAKnownToken) {
  const std::string tokens = (dir() / "tokens").string();
  std::ofstream(tokens) << "fleet aaaaaaaaaaaaaaaaaaaaaaaa car-\n";
  StartServer({"--auth_tokens=" + tokens, "--max_connection_age_s=600", "--resource_quota_mb=256",
               "--keepalive_time_ms=20000", "--max_concurrent_streams=8"});
  auto stub = v1::LidarCast::NewStub(channel_);
  const SensorConfig sensor = testing::SmallMetadata().sensor;
  auto call = [&](const std::string& token, const std::string& id) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
    v1::PredictNextRequest req;
    *req.mutable_scan() = testing::PointScan(sensor, id, 1);
    v1::PredictNextResponse r;
    return stub->PredictNext(&ctx, req, &r).error_code();
  };
  EXPECT_EQ(call("", "car-1"), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(call("aaaaaaaaaaaaaaaaaaaaaaab", "car-1"), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(call("aaaaaaaaaaaaaaaaaaaaaaaa", "bus-1"), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(call("aaaaaaaaaaaaaaaaaaaaaaaa", "car-1"), grpc::StatusCode::OK) << Log();
  {
    grpc::ClientContext ctx;
    v1::ModelInfo info;
    EXPECT_EQ(stub->GetModelInfo(&ctx, {}, &info).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  }
  EXPECT_EQ(Health(), grpc::health::v1::HealthCheckResponse::SERVING);  // health stays open
  ASSERT_EQ(kill(pid_, SIGTERM), 0);
  EXPECT_EQ(WaitExit(30), 0) << Log();
}

TEST_F(ServerProcess, RefusesToStartOnABadTokenFile) {
  const std::string tokens = (dir() / "tokens").string();
  std::ofstream(tokens) << "fleet short car-\n";
  const std::vector<std::string> args = {LIDARCAST_SERVER_BINARY, "--auth_tokens=" + tokens,
                                         "--baselines_only", "--metrics_port=0"};
  log_ = (dir() / "server.log").string();
  pid_ = Spawn(args, log_);
  ASSERT_GT(pid_, 0);
  EXPECT_EQ(WaitExit(30), 1);
  EXPECT_NE(Log().find("16 characters"), std::string::npos) << Log();
}

}  // namespace
}  // namespace lidarcast
