// The client library against an in-process server: unary calls, retries, streams, decoding of
// compact predictions, and reconnect with re-warm after a server restart.
#include "lidarcast/client/client.h"

#include <gtest/gtest.h>

#include <future>
#include <set>

#include "lidarcast/client/sensor_stream.h"
#include "lidarcast/geometry/chamfer.h"
#include "lidarcast/geometry/pose.h"
#include "lidarcast/io/wire_format.h"
#include "synthetic_scan.h"
#include "test_server.h"

namespace lidarcast {
namespace {

using client::Client;
using client::ClientOptions;
using client::SensorStream;
using client::SensorStreamOptions;
using client::StreamAnswer;
using testing::TestServer;

std::unique_ptr<Client> ConnectTo(int port) {
  ClientOptions o;
  o.target = "127.0.0.1:" + std::to_string(port);
  o.initial_backoff = std::chrono::milliseconds(10);
  return std::move(*Client::Connect(o));
}

PointCloud Cloud(const SensorConfig& sensor, int i) {
  testing::SyntheticScanOptions o;
  o.azimuth_steps = 400;
  o.seed = i + 1;
  PointCloud c = testing::SyntheticScan(sensor, o);
  for (auto& p : c.points) p.x() -= 0.4f * i;
  return c;
}

TEST(Client, UnaryCallsAndModelInfo) {
  TestServer s;
  auto c = ConnectTo(s.port());
  ASSERT_TRUE(c->WaitForReady(std::chrono::seconds(5)).ok());
  absl::StatusOr<v1::ModelInfo> info = c->GetModelInfo();
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->past_frames(), 5);
  v1::PredictRequest req;
  for (int i = 0; i < 5; ++i) {
    *req.add_scans() = client::MakeScan("u-1", i + 1, i * 100000, Cloud(s.sensor(), i));
  }
  absl::StatusOr<v1::Prediction> p = c->Predict(req);
  ASSERT_TRUE(p.ok()) << p.status();
  EXPECT_EQ(p->frames_size(), 5);
  EXPECT_EQ(c->CloseSession("nobody").code(), absl::StatusCode::kNotFound);
}

TEST(Client, RangeAnswersAreReprojectedWithTheSensorOfTheModelThatMadeThem) {
  v1::ModelInfo info;  // the default model 16 x 128; a second one of an 8 x 64 sensor
  info.mutable_sensor()->set_name("small");
  info.mutable_sensor()->set_height(16);
  info.mutable_sensor()->set_width(128);
  info.mutable_sensor()->set_fov_up_deg(3);
  info.mutable_sensor()->set_fov_down_deg(-25);
  info.mutable_sensor()->set_max_range_m(85);
  v1::ModelVersionStatus* other = info.add_versions();
  other->set_name("eight");
  *other->mutable_sensor() = info.sensor();
  other->mutable_sensor()->set_name("eight-beams");
  other->mutable_sensor()->set_height(8);
  other->mutable_sensor()->set_width(64);
  v1::Prediction p;
  p.set_encoding(v1::PREDICTION_ENCODING_RANGE_IMAGE_U16);
  p.set_model("eight");
  *p.add_frames()->mutable_data() =
      EncodeRangeImageU16(std::vector<uint16_t>(8 * 64, QuantizeRange(10.0f)));
  EXPECT_EQ(client::SensorOfAnswer(p, info).height, 8);
  absl::StatusOr<std::vector<PointCloud>> clouds = client::PredictionClouds(p, info);
  ASSERT_TRUE(clouds.ok()) << clouds.status();
  EXPECT_EQ((*clouds)[0].size(), 8u * 64u);
  p.set_model("");  // the default model's geometry: the image is the wrong size for it
  EXPECT_EQ(client::SensorOfAnswer(p, info).height, 16);
  EXPECT_FALSE(client::PredictionClouds(p, info).ok());
}

TEST(Client, UnavailableServersAreRetriedThenReported) {
  ClientOptions o;
  o.target = "127.0.0.1:1";  // nothing listens there
  o.max_attempts = 3;
  o.initial_backoff = std::chrono::milliseconds(20);
  o.deadline = std::chrono::milliseconds(500);
  auto c = std::move(*Client::Connect(o));
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<v1::ModelInfo> info = c->GetModelInfo();
  EXPECT_EQ(info.status().code(), absl::StatusCode::kUnavailable);
  // 20 + 40 ms of backoff, each spread over half to one and a half times.
  EXPECT_GE(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(30));
}

TEST(Client, RetryDelaysAreSpreadAroundTheBackoff) {
  std::set<int64_t> seen;
  for (int i = 0; i < 200; ++i) {
    const int64_t ms = client::Jittered(std::chrono::milliseconds(100)).count();
    EXPECT_GE(ms, 50);
    EXPECT_LE(ms, 150);
    seen.insert(ms);
  }
  EXPECT_GT(seen.size(), 20u);  // not one fixed delay
}

// PredictNext is not idempotent: the same scan again is a duplicate, which a first try gets as
// the server's ALREADY_EXISTS (a retry would get it rephrased as "accepted by an earlier try").
TEST(Client, ADuplicatePredictNextIsAlreadyExistsAndLeavesTheSessionIntact) {
  TestServer s;
  auto c = ConnectTo(s.port());
  v1::PredictNextRequest req;
  *req.mutable_scan() = client::MakeScan("d-1", 1, 0, Cloud(s.sensor(), 0));
  ASSERT_TRUE(c->PredictNext(req).ok());
  absl::StatusOr<v1::PredictNextResponse> again = c->PredictNext(req);
  EXPECT_EQ(again.status().code(), absl::StatusCode::kAlreadyExists);
  EXPECT_NE(again.status().message().find("is a duplicate"), std::string::npos);
  *req.mutable_scan() = client::MakeScan("d-1", 2, 100000, Cloud(s.sensor(), 1));
  EXPECT_TRUE(c->PredictNext(req).ok());
}

// Poses on the scans replace scan registration: a sensor that stands still by its poses gets
// the last scan back from constant velocity; one that moves by its poses gets it moved.
TEST(Client, ScanPosesReachTheBaselines) {
  TestServer s;
  auto c = ConnectTo(s.port());
  const v1::ModelInfo info = *c->GetModelInfo();
  auto predict = [&](const std::string& predictor, double step_m) {
    v1::PredictRequest req;
    req.mutable_options()->set_predictor(predictor);
    for (int i = 0; i < 5; ++i) {
      v1::Scan scan = client::MakeScan("p", i + 1, 0, Cloud(s.sensor(), 0));
      Pose pose = Pose::Identity();
      pose.translation().x() = step_m * i;
      client::SetScanPose(pose, &scan);
      *req.add_scans() = scan;
    }
    absl::StatusOr<v1::Prediction> p = c->Predict(req);
    EXPECT_TRUE(p.ok()) << p.status();
    return *client::PredictionClouds(*p, info);
  };
  const std::vector<PointCloud> last = predict("identity", 0.0);
  const std::vector<PointCloud> still = predict("constant_velocity", 0.0);
  const std::vector<PointCloud> moving = predict("constant_velocity", 2.0);
  ASSERT_EQ(still.size(), 5u);
  EXPECT_LT(ChamferDistance(still[4].points, last[4].points)->distance, 1e-3);
  EXPECT_GT(ChamferDistance(moving[4].points, last[4].points)->distance, 1.0);
}

TEST(Client, CompactPredictionsDecodeToThePointPredictions) {
  TestServer s;
  auto c = ConnectTo(s.port());
  const v1::ModelInfo info = *c->GetModelInfo();
  v1::PredictRequest req;
  for (int i = 0; i < 5; ++i)
    *req.add_scans() = client::MakeScan("u", i + 1, 0, Cloud(s.sensor(), i));
  const v1::Prediction points = *c->Predict(req);
  req.mutable_options()->set_prediction_encoding(v1::PREDICTION_ENCODING_RANGE_IMAGE_U16);
  const v1::Prediction compact = *c->Predict(req);
  auto a = client::PredictionClouds(points, info);
  auto b = client::PredictionClouds(compact, info);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->size(), 5u);
  size_t wire_points = 0, wire_compact = 0;
  for (int f = 0; f < 5; ++f) {
    ASSERT_EQ((*a)[f].size(), (*b)[f].size());
    for (size_t k = 0; k < (*a)[f].size(); ++k) {
      EXPECT_LT(((*a)[f].points[k] - (*b)[f].points[k]).norm(), 0.002f);  // 2 mm steps
    }
    wire_points += points.frames(f).data().size();
    wire_compact += compact.frames(f).data().size();
  }
  EXPECT_GT(wire_points, 0u);
  EXPECT_GT(wire_compact, 0u);
}

TEST(SensorStream, DeliversOneAnswerPerScanInOrder) {
  TestServer s;
  auto c = ConnectTo(s.port());
  SensorStreamOptions o;
  o.sensor_id = "s-1";
  o.max_outstanding = 16;  // all seven are pushed before any answer is read
  auto stream = std::move(*SensorStream::Open(c.get(), o));
  for (int i = 0; i < 7; ++i) {
    ASSERT_TRUE(stream->Push(client::MakeScan("s-1", i + 1, 0, Cloud(s.sensor(), i))).ok());
  }
  for (int i = 0; i < 7; ++i) {
    std::optional<StreamAnswer> a = stream->Read(std::chrono::seconds(10));
    ASSERT_TRUE(a.has_value());
    EXPECT_EQ(a->sequence, static_cast<uint64_t>(i + 1));
    EXPECT_EQ(a->response.has_prediction(), i >= 4);
  }
  EXPECT_TRUE(stream->Close().ok());
}

TEST(SensorStream, ReconnectsAfterARestartAndIsWarmAtOnce) {
  auto server = std::make_unique<TestServer>();
  const int port = server->port();
  const SensorConfig sensor = server->sensor();
  auto c = ConnectTo(port);
  SensorStreamOptions o;
  o.sensor_id = "s-2";
  o.replay_scans = 4;
  o.max_outstanding = 16;
  auto stream = std::move(*SensorStream::Open(c.get(), o));
  for (int i = 0; i < 6; ++i) {
    ASSERT_TRUE(stream->Push(client::MakeScan("s-2", i + 1, 0, Cloud(sensor, i))).ok());
  }
  for (int i = 0; i < 6; ++i) ASSERT_TRUE(stream->Read(std::chrono::seconds(10)).has_value());

  server.reset();  // the replica goes away with the stream's session
  server = std::make_unique<TestServer>(server::ServiceOptions{}, true, port);
  ASSERT_EQ(server->port(), port);
  // The next scans: the first may find the stream broken and reconnect; each gets an answer, and
  // thanks to the replayed P-1 scans the first one after the restart is already a prediction.
  std::vector<StreamAnswer> answers;
  for (int i = 6; i < 9; ++i) {
    absl::Status pushed = stream->Push(client::MakeScan("s-2", i + 1, 0, Cloud(sensor, i)));
    ASSERT_TRUE(pushed.ok()) << pushed;
    std::optional<StreamAnswer> a = stream->Read(std::chrono::seconds(10));
    ASSERT_TRUE(a.has_value());
    answers.push_back(*a);
  }
  EXPECT_GE(stream->reconnects(), 1);
  int predictions = 0;
  for (const auto& a : answers) {
    EXPECT_FALSE(a.response.has_warming_up()) << a.response.DebugString();
    predictions += a.response.has_prediction();
  }
  EXPECT_GE(predictions, 2);  // a scan in flight during the break may be answered UNAVAILABLE
  EXPECT_TRUE(answers.back().response.has_prediction());
  EXPECT_TRUE(stream->Close().ok());
}

TEST(SensorStream, ACallPastItsDeadlineIsReplacedWarmOnTheSameReaderThread) {
  TestServer s;
  auto c = ConnectTo(s.port());
  SensorStreamOptions o;
  o.sensor_id = "s-5";
  o.call_deadline = std::chrono::milliseconds(600);
  o.max_outstanding = 16;
  auto stream = std::move(*SensorStream::Open(c.get(), o));
  uint64_t sequence = 0;
  const auto push_and_read = [&] {
    ++sequence;
    EXPECT_TRUE(
        stream->Push(client::MakeScan("s-5", sequence, 0, Cloud(s.sensor(), sequence))).ok());
    return stream->Read(std::chrono::seconds(10));
  };
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(push_and_read().has_value());
  for (int round = 0; round < 3; ++round) {
    std::this_thread::sleep_for(std::chrono::milliseconds(800));  // the call's deadline passes
    std::optional<StreamAnswer> a = push_and_read();
    ASSERT_TRUE(a.has_value());
    // The new call was re-warmed with the last P-1 scans: a prediction at once.
    EXPECT_TRUE(a->response.has_prediction()) << a->response.DebugString();
  }
  EXPECT_GE(stream->reconnects(), 3);
  EXPECT_EQ(stream->reader_threads(), 1);
  EXPECT_TRUE(stream->Close().ok());
}

// The server stops reading a stream while it has max_unanswered_per_stream scans unanswered; the
// client must go on reading answers while a Push waits to write, or both wait for each other.
TEST(SensorStream, KeepsReadingAnswersWhileTheServerStopsReadingScans) {
  server::ServiceOptions so;
  so.max_unanswered_per_stream = 1;
  TestServer s(so);
  auto c = ConnectTo(s.port());
  SensorStreamOptions o;
  o.sensor_id = "s-3";
  constexpr int kScans = 150;
  o.max_outstanding = kScans;
  std::atomic<int> answered{0};
  auto stream = std::move(
      *SensorStream::Open(c.get(), o, [&](const StreamAnswer&) { answered.fetch_add(1); }));
  std::vector<v1::Scan> scans;
  for (int i = 0; i < kScans; ++i) {
    scans.push_back(client::MakeScan("s-3", i + 1, 0, Cloud(s.sensor(), i % 10)));
  }
  auto pushes = std::async(std::launch::async, [&] {
    for (const v1::Scan& scan : scans) {
      if (!stream->Push(scan).ok()) return false;
    }
    return true;
  });
  ASSERT_EQ(pushes.wait_for(std::chrono::seconds(60)), std::future_status::ready)
      << "Push is stuck: client and server wait for each other";
  EXPECT_TRUE(pushes.get());
  EXPECT_TRUE(stream->Close(std::chrono::seconds(30)).ok());
  EXPECT_EQ(answered.load(), kScans);
}

TEST(SensorStream, RefusesScansBeyondItsCapOfOutstandingOnes) {
  server::ServiceOptions so;
  so.batcher.max_queue_delay_us = 3000000;  // windows wait 3 s for their batch to fill
  so.batcher.max_batch_size = 64;
  so.max_queued_per_sensor = 64;
  so.max_unanswered_per_stream = 64;
  so.warm_up = false;
  TestServer s(so);
  auto c = ConnectTo(s.port());
  SensorStreamOptions o;
  o.sensor_id = "s-4";
  o.max_outstanding = 2;
  auto stream = std::move(*SensorStream::Open(c.get(), o));
  int refused = 0;
  uint64_t sequence = 1;  // a refused scan is sent again (a skipped number would be a gap)
  for (int i = 0; i < 20; ++i) {
    absl::Status pushed = stream->Push(client::MakeScan("s-4", sequence, 0, Cloud(s.sensor(), i)));
    if (pushed.ok()) ++sequence;
    if (absl::IsResourceExhausted(pushed)) ++refused;
    EXPECT_LE(stream->outstanding(), 2);
  }
  EXPECT_GE(refused, 14);  // at most the 4 warming-up scans and 2 windows got in
  EXPECT_TRUE(stream->Close(std::chrono::milliseconds(500)).ok());
}

}  // namespace
}  // namespace lidarcast
