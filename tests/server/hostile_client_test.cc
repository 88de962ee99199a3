// Clients that misbehave, over a real gRPC channel: other callers' sessions, forged headers,
// bearer tokens, sequence jumps, retries after refusals, bad poses, huge strings and cancels
// with work in flight. None of them may disturb another client's session.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <future>
#include <thread>

#include "lidarcast/server/caller_identity.h"
#include "test_server.h"

namespace lidarcast {
namespace {

using testing::PointScan;
using testing::TestServer;
using Stream = grpc::ClientReaderWriter<v1::StreamPredictRequest, v1::StreamPredictResponse>;

struct Caller {
  std::string token;      // bearer token, "" for none
  std::string header_id;  // x-sensor-id, "" for none
};

void Prepare(grpc::ClientContext* ctx, const Caller& caller) {
  ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  if (!caller.token.empty()) ctx->AddMetadata("authorization", "Bearer " + caller.token);
  if (!caller.header_id.empty()) ctx->AddMetadata(server::kSensorIdHeader, caller.header_id);
}

grpc::Status Next(TestServer& s, const v1::Scan& scan, v1::PredictNextResponse* out,
                  const Caller& caller = {}, const v1::SessionOptions& options = {}) {
  grpc::ClientContext ctx;
  Prepare(&ctx, caller);
  v1::PredictNextRequest req;
  *req.mutable_scan() = scan;
  *req.mutable_options() = options;
  return s.stub().PredictNext(&ctx, req, out);
}

grpc::Status Close(TestServer& s, const std::string& id, const Caller& caller = {}) {
  grpc::ClientContext ctx;
  Prepare(&ctx, caller);
  v1::CloseSessionRequest req;
  req.set_sensor_id(id);
  v1::CloseSessionResponse r;
  return s.stub().CloseSession(&ctx, req, &r);
}

// One answer per scan written; reads them as they come.
class OpenStream {
 public:
  explicit OpenStream(TestServer& s, const Caller& caller = {}) {
    Prepare(&ctx_, caller);
    stream_ = s.stub().StreamPredict(&ctx_);
  }
  v1::StreamPredictResponse Send(const v1::Scan& scan) {
    v1::StreamPredictRequest req;
    *req.mutable_scan() = scan;
    EXPECT_TRUE(stream_->Write(req));
    v1::StreamPredictResponse r;
    EXPECT_TRUE(stream_->Read(&r));
    return r;
  }
  grpc::Status End() {
    stream_->WritesDone();
    v1::StreamPredictResponse r;
    while (stream_->Read(&r)) {
    }
    return stream_->Finish();
  }
  grpc::ClientContext& context() { return ctx_; }
  Stream& stream() { return *stream_; }

 private:
  grpc::ClientContext ctx_;
  std::unique_ptr<Stream> stream_;
};

TEST(HostileClients, AStreamsSessionCannotBeFedOrClosedByAnotherCall) {
  TestServer s;
  OpenStream owner(s);
  for (uint64_t i = 1; i <= 3; ++i) {
    ASSERT_TRUE(owner.Send(PointScan(s.sensor(), "car-1", i, 0.4 * i)).has_warming_up());
  }
  v1::PredictNextResponse r;
  // The attack of the hardening issue: another caller's scan with the highest sequence number.
  grpc::Status fed = Next(s, PointScan(s.sensor(), "car-1", ~uint64_t{0}), &r);
  EXPECT_EQ(fed.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << fed.error_message();
  EXPECT_EQ(Close(s, "car-1").error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  // The owner never notices.
  for (uint64_t i = 4; i <= 8; ++i) {
    v1::StreamPredictResponse a = owner.Send(PointScan(s.sensor(), "car-1", i, 0.4 * i));
    EXPECT_FALSE(a.has_error()) << a.error().message();
    EXPECT_EQ(a.has_prediction(), i >= 5);
  }
  EXPECT_TRUE(owner.End().ok());
}

TEST(HostileClients, AnXSensorIdHeaderNamingAnotherSensorIsRefused) {
  TestServer s;
  v1::PredictNextResponse r;
  grpc::Status st = Next(s, PointScan(s.sensor(), "car-1", 1), &r, {"", "car-2"});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_TRUE(Next(s, PointScan(s.sensor(), "car-1", 1), &r, {"", "car-1"}).ok());
  OpenStream forged(s, {"", "car-2"});
  v1::StreamPredictResponse a = forged.Send(PointScan(s.sensor(), "car-1", 1));
  ASSERT_TRUE(a.has_error());
  EXPECT_EQ(a.error().code(), static_cast<int>(grpc::StatusCode::PERMISSION_DENIED));
  forged.End();
}

TEST(HostileClients, BearerTokensBindSensorsAndSessionsToTheirIdentity) {
  server::ServiceOptions options;
  options.auth_tokens = *server::TokenTable::Parse(
      "# identity token prefixes\n"
      "fleet-a aaaaaaaaaaaaaaaaaaaa fleet-a/\n"
      "ops     bbbbbbbbbbbbbbbbbbbb *\n");
  TestServer s(options);
  const Caller a{"aaaaaaaaaaaaaaaaaaaa", ""}, ops{"bbbbbbbbbbbbbbbbbbbb", ""};
  v1::PredictNextResponse r;
  EXPECT_EQ(Next(s, PointScan(s.sensor(), "fleet-a/1", 1), &r).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(
      Next(s, PointScan(s.sensor(), "fleet-a/1", 1), &r, {"aaaaaaaaaaaaaaaaaaab", ""}).error_code(),
      grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(Next(s, PointScan(s.sensor(), "fleet-b/1", 1), &r, a).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  ASSERT_TRUE(Next(s, PointScan(s.sensor(), "fleet-a/1", 1), &r, a).ok());
  // Another identity may neither feed nor close nor take over fleet-a's session.
  EXPECT_EQ(Next(s, PointScan(s.sensor(), "fleet-a/1", 2), &r, ops).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(Close(s, "fleet-a/1", ops).error_code(), grpc::StatusCode::PERMISSION_DENIED);
  {
    OpenStream takeover(s, ops);
    v1::StreamPredictResponse t = takeover.Send(PointScan(s.sensor(), "fleet-a/1", 3));
    ASSERT_TRUE(t.has_error());
    EXPECT_EQ(t.error().code(), static_cast<int>(grpc::StatusCode::PERMISSION_DENIED));
    takeover.End();
  }
  ASSERT_TRUE(Next(s, PointScan(s.sensor(), "fleet-a/1", 2), &r, a).ok());
  EXPECT_EQ(r.warming_up().scans_needed(), 3);  // nothing of the others' scans got in
  EXPECT_TRUE(Close(s, "fleet-a/1", a).ok());
}

TEST(HostileClients, TokenFilesAreValidated) {
  EXPECT_FALSE(server::TokenTable::Parse("").ok());
  EXPECT_FALSE(server::TokenTable::Parse("a short *\n").ok());
  EXPECT_FALSE(server::TokenTable::Parse("a aaaaaaaaaaaaaaaaaaaa\n").ok());
  EXPECT_FALSE(
      server::TokenTable::Parse("a aaaaaaaaaaaaaaaaaaaa *\nb aaaaaaaaaaaaaaaaaaaa *\n").ok());
  absl::StatusOr<server::TokenTable> t =
      server::TokenTable::Parse("a aaaaaaaaaaaaaaaaaaaa x/,y/\n");
  ASSERT_TRUE(t.ok());
  const server::AuthToken* found = t->Find("aaaaaaaaaaaaaaaaaaaa");
  ASSERT_NE(found, nullptr);
  EXPECT_TRUE(server::SensorAllowed(*found, "y/7"));
  EXPECT_FALSE(server::SensorAllowed(*found, "z/7"));
  EXPECT_EQ(t->Find("aaaaaaaaaaaaaaaaaaa"), nullptr);
}

TEST(HostileClients, ARefusedWindowLeavesTheSessionSoThatItsRetryIsAccepted) {
  TestServer s;
  v1::PredictNextResponse r;
  for (uint64_t i = 1; i <= 4; ++i) {
    ASSERT_TRUE(Next(s, PointScan(s.sensor(), "car-1", i, 0.4 * i), &r).ok());
  }
  s.state().batcher().Stop();  // every window from now on is refused (UNAVAILABLE)
  grpc::Status refused = Next(s, PointScan(s.sensor(), "car-1", 5, 2.0), &r);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_EQ(s.state().sessions().Find("car-1")->scans_accepted(), 4u);
  // The retry of scan 5 is not a "duplicate": it reaches the queue again.
  grpc::Status retry = Next(s, PointScan(s.sensor(), "car-1", 5, 2.0), &r);
  EXPECT_EQ(retry.error_code(), grpc::StatusCode::UNAVAILABLE) << retry.error_message();
}

TEST(HostileClients, PosesThatAreNotRigidOrFarOffAreRefused) {
  TestServer s;
  v1::PredictNextResponse r;
  v1::Scan shear = PointScan(s.sensor(), "car-1", 1);
  const double matrix[12] = {1, 0.5, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};  // determinant 1, a shear
  for (double v : matrix) shear.mutable_pose()->add_matrix(v);
  grpc::Status st = Next(s, shear, &r);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("not a rotation"), std::string::npos) << st.error_message();
  v1::Scan far = PointScan(s.sensor(), "car-1", 1);
  const double moved[12] = {1, 0, 0, 2e4, 0, 1, 0, 0, 0, 0, 1, 0};
  for (double v : moved) far.mutable_pose()->add_matrix(v);
  st = Next(s, far, &r);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("translation"), std::string::npos) << st.error_message();
}

TEST(HostileClients, HugeStringsAreNotEchoedBackInFull) {
  TestServer s;
  v1::PredictNextResponse r;
  v1::SessionOptions options;
  options.set_predictor(std::string(100000, 'x'));
  grpc::Status st = Next(s, PointScan(s.sensor(), "car-1", 1), &r, {}, options);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_LT(st.error_message().size(), 400u);
  EXPECT_EQ(server::BoundedEcho(std::string(300, 'y')).substr(200), "... (300 bytes)");
}

TEST(HostileClients, StreamsCancelledWithWorkInFlightLeaveTheServerServing) {
  server::ServiceOptions options;
  options.batcher.max_queue_delay_us = 2000;
  TestServer s(options);
  // scripts/sanitize.sh runs 1,000 rounds under ASAN and TSAN.
  const char* rounds_env = std::getenv("LIDARCAST_CANCEL_ROUNDS");
  const int rounds = rounds_env != nullptr ? std::max(1, std::atoi(rounds_env)) : 60;
  for (int round = 0; round < rounds; ++round) {
    grpc::ClientContext ctx;
    std::unique_ptr<Stream> stream = s.stub().StreamPredict(&ctx);
    for (uint64_t i = 1; i <= 6; ++i) {
      v1::StreamPredictRequest req;
      *req.mutable_scan() = PointScan(s.sensor(), "churn", i, 0.3 * i);
      if (!stream->Write(req)) break;
    }
    if (round % 3 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(round % 7));
    ctx.TryCancel();  // windows queued or computing
    v1::StreamPredictResponse r;
    while (stream->Read(&r)) {
    }
    stream->Finish();
  }
  // Every churned session is gone and another sensor is served as before.
  for (int i = 0; i < 200 && s.state().sessions().size() > 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(s.state().sessions().size(), 0);
  v1::PredictNextResponse r;
  for (uint64_t i = 1; i <= 5; ++i) {
    ASSERT_TRUE(Next(s, PointScan(s.sensor(), "car-9", i, 0.4 * i), &r).ok());
  }
  EXPECT_TRUE(r.has_prediction());
}

// A channel whose HTTP/2 window holds less than one answer and never grows: a client that does not
// read stalls the server's first large write.
std::shared_ptr<grpc::Channel> NarrowChannel(const TestServer& s) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 4096);
  return grpc::CreateCustomChannel("127.0.0.1:" + std::to_string(s.port()),
                                   grpc::InsecureChannelCredentials(), args);
}

// A stream of the identity predictor (answers of F full scans) that never reads; Finish blocks
// until the server ends it.
class NeverReadingStream {
 public:
  NeverReadingStream(const TestServer& s, const std::string& sensor_id, int scans)
      : stub_(v1::LidarCast::NewStub(NarrowChannel(s))) {
    ctx_.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    stream_ = stub_->StreamPredict(&ctx_);
    writer_ = std::thread([this, &s, sensor_id, scans] {
      for (int i = 1; i <= scans; ++i) {
        v1::StreamPredictRequest req;
        req.mutable_options()->set_predictor("identity");
        *req.mutable_scan() = PointScan(s.sensor(), sensor_id, i, 0.3 * i);
        if (!stream_->Write(req)) return;
      }
    });
  }
  ~NeverReadingStream() {
    ctx_.TryCancel();
    if (writer_.joinable()) writer_.join();
  }
  // After the server has ended the call: drains what the client had buffered (gRPC hands out the
  // status only after them), then the status.
  grpc::Status Finish() {
    v1::StreamPredictResponse r;
    while (stream_->Read(&r)) {
    }
    writer_.join();
    return stream_->Finish();
  }
  grpc::ClientContext& context() { return ctx_; }

 private:
  std::unique_ptr<v1::LidarCast::Stub> stub_;
  grpc::ClientContext ctx_;
  std::unique_ptr<Stream> stream_;
  std::thread writer_;
};

template <typename Predicate>
bool WaitFor(Predicate done, std::chrono::milliseconds limit = std::chrono::seconds(10)) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (!done()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

TEST(HostileClients, AStreamThatReadsNothingIsCancelledWithItsReasonAndFreesItsAnswers) {
  server::ServiceOptions options;
  options.write_stall_timeout_ms = 400;
  options.housekeeping_period_ms = 20;
  options.warm_up = false;
  TestServer s(options);
  NeverReadingStream stalled(s, "mute-1", 12);
  ASSERT_TRUE(WaitFor([&] { return s.state().pipeline().unwritten_bytes() > 4096; }));
  // Others are served meanwhile.
  v1::PredictNextResponse r;
  for (uint64_t i = 1; i <= 5; ++i) {
    ASSERT_TRUE(Next(s, PointScan(s.sensor(), "car-9", i, 0.4 * i), &r).ok());
  }
  EXPECT_TRUE(r.has_prediction());
  // The server cancels the stream and frees its answers while the client still reads nothing.
  const auto start = std::chrono::steady_clock::now();
  ASSERT_TRUE(WaitFor([&] { return s.state().sessions().Find("mute-1") == nullptr; }));
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  EXPECT_TRUE(WaitFor([&] { return s.state().pipeline().unwritten_bytes() == 0; }));
  EXPECT_TRUE(WaitFor([&] { return s.state().write_watchdog().watched() == 0; }));
  EXPECT_GE(s.Metric("lidarcast_dropped_total{reason=\"write_stalled\"}"), 1);
  // The client learns why once it reads.
  grpc::Status st = stalled.Finish();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << st.error_message();
  EXPECT_NE(st.error_message().find("read no answer for 400 ms"), std::string::npos)
      << st.error_message();
}

TEST(HostileClients, UnwrittenAnswersOverTheGlobalBudgetStopNewWindowsNotTheStreams) {
  server::ServiceOptions options;
  options.write_stall_timeout_ms = 0;  // the stalled stream stays
  options.max_unwritten_bytes = 4096;
  options.warm_up = false;
  TestServer s(options);
  auto stalled = std::make_unique<NeverReadingStream>(s, "mute-1", 12);
  ASSERT_TRUE(WaitFor([&] { return s.state().pipeline().unwritten_bytes() > 4096; }));
  OpenStream calm(s);
  v1::StreamPredictResponse r;
  uint64_t i = 1;
  for (; i <= 12; ++i) {
    r = calm.Send(PointScan(s.sensor(), "car-2", i, 0.4 * i));
    if (!r.has_warming_up()) break;
  }
  ASSERT_TRUE(r.has_error()) << r.DebugString();
  EXPECT_EQ(r.error().code(), static_cast<int>(grpc::StatusCode::RESOURCE_EXHAUSTED));
  EXPECT_NE(r.error().message().find("have not read yet"), std::string::npos);
  // Once the mute client is gone, its answers are freed and the calm stream is computed again.
  stalled.reset();
  ASSERT_TRUE(WaitFor([&] { return s.state().pipeline().unwritten_bytes() < 4096; }));
  ++i;
  r = calm.Send(PointScan(s.sensor(), "car-2", i, 0.4 * i));
  EXPECT_TRUE(r.has_prediction()) << r.DebugString();
  EXPECT_TRUE(calm.End().ok());
}

TEST(HostileClients, OneSensorCannotQueueMoreThanItsShareOfWindows) {
  server::ServiceOptions options;
  options.max_queued_per_sensor = 1;
  options.batcher.max_queue_delay_us = 1500000;  // a window waits 1.5 s for its batch to fill
  options.warm_up = false;
  TestServer s(options);
  v1::PredictNextResponse r;
  for (uint64_t i = 1; i <= 4; ++i) {
    ASSERT_TRUE(Next(s, PointScan(s.sensor(), "car-1", i, 0.4 * i), &r).ok());
  }
  auto waiting = std::async(std::launch::async, [&] {
    v1::PredictNextResponse first;
    return Next(s, PointScan(s.sensor(), "car-1", 5, 2.0), &first).error_code();
  });
  while (s.state().batcher().queue_depth() == 0 &&
         s.state().sessions().Find("car-1")->queued_windows() == 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  grpc::Status second = Next(s, PointScan(s.sensor(), "car-1", 6, 2.4), &r);
  EXPECT_EQ(second.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << second.error_message();
  EXPECT_NE(second.error_message().find("share of the queue"), std::string::npos);
  // Another sensor is not held back by car-1's share: its window joins the waiting batch.
  for (uint64_t i = 1; i <= 5; ++i) {
    ASSERT_TRUE(Next(s, PointScan(s.sensor(), "car-2", i, 0.4 * i), &r).ok());
  }
  EXPECT_TRUE(r.has_prediction());
  EXPECT_EQ(waiting.get(), grpc::StatusCode::OK);
  // The refused scan was taken back: its retry is computed.
  EXPECT_TRUE(Next(s, PointScan(s.sensor(), "car-1", 6, 2.4), &r).ok());
  EXPECT_TRUE(r.has_prediction());
}

}  // namespace
}  // namespace lidarcast
