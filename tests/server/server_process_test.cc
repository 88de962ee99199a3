// The real lidarcast-server binary as a process: health, metrics endpoint and the SIGTERM drain.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <limits>
#include <thread>
#include <vector>

#include "grpc/health/v1/health.grpc.pb.h"
#include "lidarcast/io/wire_format.h"
#include "lidarcast/network/model_file.h"
#include "model_test_util.h"
#include "synthetic_scan.h"
#include "test_paths.h"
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
  // model: a model file; empty: a small random TCNet.
  void StartServer(const std::vector<std::string>& extra = {}, std::string model = "") {
    if (model.empty()) {
      model = (dir() / "small.lcm").string();
      LoadedModel m;
      m.metadata = testing::SmallMetadata();
      m.net = TCNet(m.metadata.network);
      testing::RandomizeNet(m.net, 3);
      ASSERT_TRUE(SaveModel(model, m.metadata, m.net).ok());
    }
    port_ = FreePort();
    metrics_port_ = FreePort();
    std::vector<std::string> args = {LIDARCAST_SERVER_BINARY,
                                     "--model=" + model,
                                     "--address=127.0.0.1:" + std::to_string(port_),
                                     "--metrics_address=127.0.0.1",
                                     "--metrics_port=" + std::to_string(metrics_port_),
                                     "--drain_grace_s=20"};
    if (std::find_if(extra.begin(), extra.end(), [](const std::string& a) {
          return a.rfind("--threads", 0) == 0;
        }) == extra.end()) {
      args.push_back("--threads=1");
    }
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
  // The first answer shows that the server holds the stream: a stream still on its way when the
  // signal comes is refused like any new call.
  v1::StreamPredictResponse r;
  ASSERT_TRUE(stream->Read(&r));
  ASSERT_EQ(kill(pid_, SIGTERM), 0);
  // Everything sent before the signal is still answered, then the client ends the stream.
  int answers = 1, predictions = r.has_prediction();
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

TEST_F(ServerProcess, ReportsTheDeviceAndTheBatchingDefaultsOfTheCpu) {
  StartServer();
  auto stub = v1::LidarCast::NewStub(channel_);
  grpc::ClientContext ctx;
  v1::ModelInfo info;
  ASSERT_TRUE(stub->GetModelInfo(&ctx, {}, &info).ok());
  EXPECT_EQ(info.device(), "cpu");
  EXPECT_FALSE(info.device_name().empty());
  EXPECT_EQ(info.engines(), 1);
  EXPECT_EQ(info.max_batch_size(), 8);
  EXPECT_NE(Log().find("\"max_queue_delay_us\":\"0\""), std::string::npos) << Log();
}

TEST_F(ServerProcess, RefusesADeviceItCannotUse) {
  for (const std::string device : {"tpu", "cuda:7"}) {
    const std::vector<std::string> args = {
        LIDARCAST_SERVER_BINARY, "--model=" LIDARCAST_SOURCE_DIR "/models/tcnet-town-64x512.lcm",
        "--metrics_port=0", "--device=" + device};
    log_ = (dir() / "server.log").string();
    pid_ = Spawn(args, log_);
    ASSERT_GT(pid_, 0);
    EXPECT_EQ(WaitExit(60), 1) << device;
    EXPECT_NE(Log().find("device '" + device + "'"), std::string::npos) << Log();
  }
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

  // Rotation: SIGHUP re-reads the file; a file without tokens is refused and the new ones stay.
  auto wait_log = [&](const std::string& event) {
    for (int i = 0; i < 200 && Log().find(event) == std::string::npos; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    return Log().find(event) != std::string::npos;
  };
  std::ofstream(tokens) << "fleet bbbbbbbbbbbbbbbbbbbbbbbb car-\n";
  ASSERT_EQ(kill(pid_, SIGHUP), 0);
  ASSERT_TRUE(wait_log("\"event\":\"tokens_reloaded\"")) << Log();
  EXPECT_EQ(call("aaaaaaaaaaaaaaaaaaaaaaaa", "car-2"), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(call("bbbbbbbbbbbbbbbbbbbbbbbb", "car-2"), grpc::StatusCode::OK);
  std::ofstream(tokens) << "# nobody\n";
  ASSERT_EQ(kill(pid_, SIGHUP), 0);
  ASSERT_TRUE(wait_log("\"event\":\"tokens_not_reloaded\"")) << Log();
  EXPECT_EQ(call("bbbbbbbbbbbbbbbbbbbbbbbb", "car-3"), grpc::StatusCode::OK);
  ASSERT_EQ(kill(pid_, SIGTERM), 0);
  EXPECT_EQ(WaitExit(30), 0) << Log();
}

// Reads /proc/PID/status's VmRSS in MB.
double ResidentMb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024;
  }
  return -1;
}

// `rounds` streams, each writing `scans` requests (make(round, i), i from 1) and cancelled with
// their windows queued or computing.
void CancelChurn(v1::LidarCast::Stub& stub, int rounds, int scans,
                 const std::function<v1::StreamPredictRequest(int, uint64_t)>& make) {
  for (int round = 0; round < rounds; ++round) {
    grpc::ClientContext ctx;
    std::unique_ptr<Stream> s = stub.StreamPredict(&ctx);
    for (uint64_t i = 1; i <= static_cast<uint64_t>(scans); ++i) {
      if (!s->Write(make(round, i))) break;
    }
    ctx.TryCancel();
    v1::StreamPredictResponse r;
    while (s->Read(&r)) {
    }
    s->Finish();
  }
}

// `streams` clients on channels whose window never grows, each writing up to `scans` requests
// (make(stream, i)) and never reading an answer: the server stops reading from them or cancels
// them.
void NeverReadingStreams(int port, int streams, int scans,
                         const std::function<v1::StreamPredictRequest(int, uint64_t)>& make) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 4096);
  std::vector<std::thread> mutes;
  for (int m = 0; m < streams; ++m) {
    mutes.emplace_back([&, m] {
      auto channel = grpc::CreateCustomChannel("127.0.0.1:" + std::to_string(port),
                                               grpc::InsecureChannelCredentials(), args);
      auto mute_stub = v1::LidarCast::NewStub(channel);
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
      std::unique_ptr<Stream> s = mute_stub->StreamPredict(&ctx);
      for (uint64_t i = 1; i <= static_cast<uint64_t>(scans); ++i) {
        if (!s->Write(make(m, i))) break;  // the server cancelled the stream
      }
      ctx.TryCancel();  // never read a single answer
      s->Finish();
    });
  }
  for (auto& t : mutes) t.join();
}

// One calm sensor streams at 10 Hz through everything a hostile or broken client can do to the
// real binary; every one of its scans is answered, in order and in time, and the server lives.
TEST_F(ServerProcess, HostileClientsNeitherCrashTheServerNorDisturbACalmSensor) {
  // Sanitizer builds run several times slower: no per-window timeout there (the stream's own
  // deadline stays), so that slowness is not counted as the calm sensor's errors.
  std::vector<std::string> flags = {"--write_stall_timeout_s=1"};
  if (std::getenv("LIDARCAST_SANITIZER") != nullptr) flags.push_back("--stream_scan_timeout_ms=0");
  StartServer(flags);
  const SensorConfig sensor = testing::SmallMetadata().sensor;
  auto stub = v1::LidarCast::NewStub(channel_);

  // The calm sensor: a stream at 10 Hz for the whole test, read by its own thread.
  std::atomic<bool> stop{false};
  std::vector<double> latencies;
  int calm_sent = 0, calm_answers = 0, calm_errors = 0;
  grpc::ClientContext calm_ctx;
  std::unique_ptr<Stream> calm = stub->StreamPredict(&calm_ctx);
  std::vector<std::chrono::steady_clock::time_point> sent_at(1000);
  std::thread calm_reader([&] {
    v1::StreamPredictResponse r;
    while (calm->Read(&r)) {
      const auto now = std::chrono::steady_clock::now();
      ++calm_answers;
      if (r.has_error()) ++calm_errors;
      if (r.has_prediction()) {
        latencies.push_back(
            std::chrono::duration<double>(now - sent_at[r.prediction().sequence() % 1000]).count());
      }
    }
  });
  std::thread calm_writer([&] {
    auto next = std::chrono::steady_clock::now();
    for (uint64_t i = 1; !stop; ++i) {
      v1::StreamPredictRequest req;
      *req.mutable_scan() = testing::PointScan(sensor, "calm-1", i, 0.3 * (i % 40));
      sent_at[i % 1000] = std::chrono::steady_clock::now();
      if (!calm->Write(req)) break;
      ++calm_sent;
      next += std::chrono::milliseconds(100);
      std::this_thread::sleep_until(next);
    }
    calm->WritesDone();
  });

  const auto deadline = [] { return std::chrono::system_clock::now() + std::chrono::seconds(10); };
  // 1. Cancel churn: 120 streams cancelled with windows queued or computing.
  CancelChurn(*stub, 120, 6, [&](int round, uint64_t i) {
    v1::StreamPredictRequest req;
    *req.mutable_scan() = testing::PointScan(sensor, "churn-" + std::to_string(round % 7), i);
    return req;
  });
  // 2. Hijack attempts on the calm sensor's stream-owned session.
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(deadline());
    v1::PredictNextRequest req;
    *req.mutable_scan() = testing::PointScan(sensor, "calm-1", ~uint64_t{0});
    v1::PredictNextResponse r;
    EXPECT_EQ(stub->PredictNext(&ctx, req, &r).error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  }
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(deadline());
    v1::CloseSessionRequest req;
    req.set_sensor_id("calm-1");
    v1::CloseSessionResponse r;
    EXPECT_EQ(stub->CloseSession(&ctx, req, &r).error_code(),
              grpc::StatusCode::FAILED_PRECONDITION);
  }
  // 3. Malformed requests: no scan, a huge id, points of 1e30 and subnormals, NaN, a message over
  // the size limit. Each gets its status; none ends the server.
  auto predict_next = [&](const v1::Scan& scan, bool with_scan = true) {
    grpc::ClientContext ctx;
    ctx.set_deadline(deadline());
    v1::PredictNextRequest req;
    if (with_scan) *req.mutable_scan() = scan;
    v1::PredictNextResponse r;
    return stub->PredictNext(&ctx, req, &r);
  };
  EXPECT_EQ(predict_next({}, false).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  grpc::Status huge = predict_next(testing::PointScan(sensor, std::string(100000, 'h'), 1));
  EXPECT_EQ(huge.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_LT(huge.error_message().size(), 400u);
  for (float v : {1e30f, -1e30f, 1e-40f, std::numeric_limits<float>::quiet_NaN(),
                  std::numeric_limits<float>::infinity()}) {
    v1::Scan scan = testing::PointScan(sensor, "odd-1", 1);
    std::vector<float> points(3 * 1000, v);
    scan.set_data(std::string(reinterpret_cast<const char*>(points.data()), points.size() * 4));
    const grpc::StatusCode code = predict_next(scan).error_code();
    EXPECT_TRUE(code == grpc::StatusCode::OK || code == grpc::StatusCode::INVALID_ARGUMENT)
        << static_cast<int>(code) << " for " << v;
    v1::CloseSessionRequest close;
    close.set_sensor_id("odd-1");
    v1::CloseSessionResponse closed;
    grpc::ClientContext ctx;
    stub->CloseSession(&ctx, close, &closed);
  }
  {
    v1::Scan scan = testing::PointScan(sensor, "big-1", 1);
    scan.set_data(std::string(33 << 20, '\0'));  // over --max_message_bytes (32 MB)
    EXPECT_EQ(predict_next(scan).error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  }
  // 4. Never-reading clients on channels whose window never grows: the server stops reading from
  // them (or cancels them after --write_stall_timeout_s; tests/server/hostile_client_test.cc pins
  // that) and its memory stays bounded.
  const double rss_before = ResidentMb(pid_);
  NeverReadingStreams(port_, 4, 60, [&](int m, uint64_t i) {
    v1::StreamPredictRequest req;
    req.mutable_options()->set_predictor("identity");
    *req.mutable_scan() = testing::PointScan(sensor, "mute-" + std::to_string(m), i);
    return req;
  });
  EXPECT_LT(ResidentMb(pid_) - rss_before, 100) << "before " << rss_before << " MB";
  // 5. A greedy sensor at 10x its share beside the calm one, for 3 s.
  {
    std::atomic<int> greedy_exhausted{0};
    auto greedy_end = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    uint64_t i = 1;
    while (std::chrono::steady_clock::now() < greedy_end) {
      const grpc::Status st = predict_next(testing::PointScan(sensor, "greedy-1", i, 0.2 * i));
      if (st.ok()) ++i;
      if (st.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) ++greedy_exhausted;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  stop = true;
  calm_writer.join();
  calm_reader.join();
  EXPECT_TRUE(calm->Finish().ok());
  EXPECT_EQ(calm_answers, calm_sent);
  EXPECT_EQ(calm_errors, 0);
  ASSERT_FALSE(latencies.empty());
  std::sort(latencies.begin(), latencies.end());
  const double p95 = latencies[std::min(latencies.size() - 1, latencies.size() * 95 / 100)];
  const double worst = latencies.back();
  std::printf("calm sensor: %d scans, p95 %.1f ms, max %.1f ms\n", calm_sent, p95 * 1e3,
              worst * 1e3);
  // Sanitizer builds run several times slower; the budget is the Release build's. With the
  // hostile clients, the calm sensor and the server on two cores, the worst of about 50 answers is
  // the scheduler's (43-113 ms seen); a starved sensor waits seconds.
  if (std::getenv("LIDARCAST_SANITIZER") == nullptr) {
    EXPECT_LT(p95, 0.1);
    EXPECT_LT(worst, 0.3);
  }
  EXPECT_EQ(Health(), grpc::health::v1::HealthCheckResponse::SERVING);
  ASSERT_EQ(kill(pid_, SIGTERM), 0);
  EXPECT_EQ(WaitExit(30), 0) << Log();
}

// The shipped default at the HDL-64E's full 64 x 2048, on all cores, through hostile clients:
// its resident memory stays under 400 MB and it still answers a new sensor.
TEST_F(ServerProcess, HostileClientsOnTheDefaultModelLeaveItsMemoryBounded) {
  // Resident memory is the Release build's: a sanitizer's allocator keeps shadow memory and a
  // quarantine of its own (and the full-resolution windows run many times slower).
  if (std::getenv("LIDARCAST_SANITIZER") != nullptr) GTEST_SKIP() << "a sanitizer build";
  StartServer({"--write_stall_timeout_s=1", "--threads=0"},
              LIDARCAST_SOURCE_DIR "/models/fusion-hdl64e-64x2048.lcm");
  const SensorConfig sensor = *SensorPreset("hdl64e");
  const auto full_scan = [&](const std::string& id, uint64_t sequence) {
    testing::SyntheticScanOptions o;
    o.azimuth_steps = sensor.width;
    o.seed = sequence;
    PointCloud cloud = testing::SyntheticScan(sensor, o);
    for (auto& p : cloud.points) p.x() -= 0.5f * static_cast<float>(sequence);
    v1::Scan scan;
    scan.set_sensor_id(id);
    scan.set_sequence(sequence);
    scan.set_timestamp_us(static_cast<int64_t>(sequence) * 100000);
    scan.set_encoding(v1::SCAN_ENCODING_POINTS_XYZ_F32);
    scan.set_data(EncodePoints(cloud, false));
    return scan;
  };
  grpc::ChannelArguments large;  // five predicted clouds of 64 x 2048 points: 6.5 MB
  large.SetMaxReceiveMessageSize(64 << 20);
  auto stub = v1::LidarCast::NewStub(grpc::CreateCustomChannel(
      "127.0.0.1:" + std::to_string(port_), grpc::InsecureChannelCredentials(), large));
  for (int i = 0; i < 600 && Health() != grpc::health::v1::HealthCheckResponse::SERVING; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_EQ(Health(), grpc::health::v1::HealthCheckResponse::SERVING) << Log();
  const double idle = ResidentMb(pid_);

  // 1. Cancel churn: 30 streams cancelled with a window computing and more queued.
  CancelChurn(*stub, 30, 7, [&](int round, uint64_t i) {
    v1::StreamPredictRequest req;
    *req.mutable_scan() = full_scan("churn-" + std::to_string(round % 5), i);
    return req;
  });
  // 2. Hijack attempts on a stream-owned session while its owner streams.
  {
    grpc::ClientContext owner_ctx;
    std::unique_ptr<Stream> owner = stub->StreamPredict(&owner_ctx);
    v1::StreamPredictRequest req;
    *req.mutable_scan() = full_scan("owner-1", 1);
    ASSERT_TRUE(owner->Write(req));
    v1::StreamPredictResponse r;
    ASSERT_TRUE(owner->Read(&r));
    for (int attempt = 0; attempt < 10; ++attempt) {
      grpc::ClientContext ctx;
      v1::PredictNextRequest next;
      *next.mutable_scan() = full_scan("owner-1", 100 + attempt);
      v1::PredictNextResponse answer;
      EXPECT_EQ(stub->PredictNext(&ctx, next, &answer).error_code(),
                grpc::StatusCode::FAILED_PRECONDITION);
      grpc::ClientContext close_ctx;
      v1::CloseSessionRequest close;
      close.set_sensor_id("owner-1");
      v1::CloseSessionResponse closed;
      EXPECT_EQ(stub->CloseSession(&close_ctx, close, &closed).error_code(),
                grpc::StatusCode::FAILED_PRECONDITION);
    }
    owner->WritesDone();
    while (owner->Read(&r)) {
    }
    EXPECT_TRUE(owner->Finish().ok());
  }
  // 3. Never-reading streams of full scans on channels whose window never grows.
  NeverReadingStreams(port_, 4, 30, [&](int m, uint64_t i) {
    v1::StreamPredictRequest req;
    *req.mutable_scan() = full_scan("mute-" + std::to_string(m), i);
    return req;
  });
  // 4. Sessions opened by PredictNext and abandoned, never closed.
  for (int a = 0; a < 8; ++a) {
    for (uint64_t i = 1; i <= 5; ++i) {
      grpc::ClientContext ctx;
      v1::PredictNextRequest next;
      *next.mutable_scan() = full_scan("abandoned-" + std::to_string(a), i);
      v1::PredictNextResponse answer;
      const grpc::Status st = stub->PredictNext(&ctx, next, &answer);
      EXPECT_TRUE(st.ok()) << st.error_message();
    }
  }
  // The burst is over: within a few housekeeping ticks the heap gives its free memory back.
  const double peak = ResidentMb(pid_);
  double after = peak;
  for (int i = 0; i < 100 && after >= 400.0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    after = ResidentMb(pid_);
  }
  std::printf("resident: %.0f MB idle, %.0f MB right after the hostile clients, %.0f MB then\n",
              idle, peak, after);
  EXPECT_LT(after, 400.0) << "idle " << idle << " MB, right after " << peak << " MB";
  // A new sensor is still served.
  v1::PredictNextResponse answer;
  for (uint64_t i = 1; i <= 5; ++i) {
    grpc::ClientContext ctx;
    v1::PredictNextRequest next;
    *next.mutable_scan() = full_scan("after-1", i);
    const grpc::Status st = stub->PredictNext(&ctx, next, &answer);
    ASSERT_TRUE(st.ok()) << st.error_message();
  }
  EXPECT_TRUE(answer.has_prediction());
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
