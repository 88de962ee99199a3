// The unary RPCs over a real gRPC channel, and the bad-input matrix.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <thread>

#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/io/wire_format.h"
#include "lidarcast/predict/engine_predictor.h"
#include "test_server.h"

namespace lidarcast {
namespace {

using testing::PointScan;
using testing::TestServer;

grpc::Status CallPredictNext(TestServer& s, const v1::Scan& scan, v1::PredictNextResponse* out,
                             const std::string& predictor = "", int timeout_ms = 10000) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(timeout_ms));
  v1::PredictNextRequest req;
  *req.mutable_scan() = scan;
  req.mutable_options()->set_predictor(predictor);
  return s.stub().PredictNext(&ctx, req, out);
}

TEST(Service, GetModelInfoDescribesTheModel) {
  TestServer s;
  grpc::ClientContext ctx;
  v1::ModelInfo info;
  ASSERT_TRUE(s.stub().GetModelInfo(&ctx, {}, &info).ok());
  EXPECT_EQ(info.past_frames(), 5);
  EXPECT_EQ(info.future_frames(), 5);
  EXPECT_EQ(info.sensor().height(), 16);
  EXPECT_EQ(info.sensor().width(), 128);
  EXPECT_EQ(info.predictors_size(), 4);
  EXPECT_EQ(info.predictors(0), "model");
  EXPECT_FLOAT_EQ(info.range_scale_m(), kWireRangeScaleM);
  EXPECT_NE(info.metadata_json().find("\"network\""), std::string::npos);
  EXPECT_EQ(info.device(), "cpu");
  EXPECT_FALSE(info.device_name().empty());
  EXPECT_GT(info.device_memory_bytes(), 0);
  EXPECT_FALSE(info.network_path().empty());
  EXPECT_GE(info.engines(), 1);
  EXPECT_GE(info.max_batch_size(), 1);
}

TEST(Service, PredictNextWarmsUpThenPredictsWhatTheEngineGivesOffline) {
  TestServer s;
  const SensorConfig& sensor = s.sensor();
  RangeProjector projector = *RangeProjector::Create(sensor);
  PredictorInput offline;
  v1::PredictNextResponse r;
  for (uint64_t i = 0; i < 5; ++i) {
    const v1::Scan scan = PointScan(sensor, "car-1", 100 + i, 0.5 * i);
    ASSERT_TRUE(CallPredictNext(s, scan, &r).ok());
    PointCloud cloud = *DecodePoints(scan.data(), false, 1 << 20);
    std::vector<float> ranges = projector.Project(cloud).range;
    for (float& v : ranges) v = DequantizeRange(QuantizeRange(v));  // the session's 2 mm steps
    offline.past_ranges.push_back(ranges);
    if (i < 4) {
      ASSERT_TRUE(r.has_warming_up());
      EXPECT_EQ(r.warming_up().scans_needed(), 4 - static_cast<int>(i));
    }
  }
  ASSERT_TRUE(r.has_prediction());
  const v1::Prediction& p = r.prediction();
  EXPECT_EQ(p.sensor_id(), "car-1");
  EXPECT_EQ(p.sequence(), 104u);
  EXPECT_EQ(p.predictor(), "model/1");  // the network's answer, named after its model and version
  ASSERT_EQ(p.frames_size(), 5);
  EXPECT_GT(p.timings().inference_seconds(), 0.0);
  EXPECT_GE(p.timings().total_seconds(), p.timings().inference_seconds());

  PredictorOutput expected = *EnginePredictor(s.engine()).Predict(offline);
  for (int f = 0; f < 5; ++f) {
    ReprojectionOptions ro;
    ro.mask_threshold = s.engine()->metadata().network.mask_threshold;
    const PointCloud want = projector.Reproject(expected.ranges[f], expected.mask_prob[f], ro);
    ASSERT_EQ(p.frames(f).point_count(), want.size()) << "step " << f + 1;
    ASSERT_EQ(p.frames(f).data().size(), want.size() * 12);
    std::vector<float> got(want.size() * 3);
    std::memcpy(got.data(), p.frames(f).data().data(), p.frames(f).data().size());
    for (size_t k = 0; k < want.size(); ++k) {
      for (int c = 0; c < 3; ++c) ASSERT_NEAR(got[3 * k + c], want.points[k][c], 1e-4);
    }
  }
}

TEST(Service, PredictNextSessionsFindGapsAndFillThemWhenAsked) {
  TestServer s;
  v1::PredictNextResponse r;
  for (uint64_t q : {1, 2, 3, 4, 5}) {
    ASSERT_TRUE(CallPredictNext(s, PointScan(s.sensor(), "rewarm", q, 0.4 * q), &r).ok());
  }
  ASSERT_TRUE(r.has_prediction());
  ASSERT_TRUE(CallPredictNext(s, PointScan(s.sensor(), "rewarm", 9, 3.6), &r).ok());
  ASSERT_TRUE(r.has_warming_up());
  EXPECT_EQ(r.warming_up().missing_scans(), 3);
  EXPECT_EQ(r.warming_up().scans_needed(), 4);

  for (uint64_t q : {1, 2, 3, 4, 5, 7}) {
    grpc::ClientContext ctx;
    v1::PredictNextRequest req;
    *req.mutable_scan() = PointScan(s.sensor(), "fill", q, 0.4 * q);
    req.mutable_options()->set_gap_policy(v1::GAP_POLICY_FILL);
    ASSERT_TRUE(s.stub().PredictNext(&ctx, req, &r).ok());
  }
  ASSERT_TRUE(r.has_prediction()) << r.DebugString();
  EXPECT_EQ(r.prediction().filled_inputs(), 1);  // scan 6, from the answer to scan 5
  EXPECT_EQ(r.prediction().frames(0).timestamp_us(), 800000);
}

TEST(Service, PredictNextSessionsFindTimestampGaps) {
  TestServer s;
  v1::PredictNextResponse r;
  const auto call = [&](const std::string& sensor, uint64_t q, int64_t timestamp_us,
                        v1::GapPolicy policy) {
    grpc::ClientContext ctx;
    v1::PredictNextRequest req;
    *req.mutable_scan() = PointScan(s.sensor(), sensor, q, 0.4 * q);
    req.mutable_scan()->set_timestamp_us(timestamp_us);
    req.mutable_options()->set_gap_policy(policy);
    return s.stub().PredictNext(&ctx, req, &r);
  };
  for (uint64_t q : {1, 2, 3, 4, 5}) {
    ASSERT_TRUE(call("back", q, 100000 * q, v1::GAP_POLICY_REWARM).ok());
  }
  ASSERT_TRUE(r.has_prediction());
  // Scan 6 stamped before scan 5: the window starts again there.
  ASSERT_TRUE(call("back", 6, 499000, v1::GAP_POLICY_REWARM).ok());
  ASSERT_TRUE(r.has_warming_up()) << r.DebugString();
  EXPECT_NE(r.warming_up().gap().find("before"), std::string::npos) << r.DebugString();
  EXPECT_EQ(r.warming_up().scans_needed(), 4);

  // Consecutive numbers, three periods apart: rewarmed even under fill (numbers and time disagree).
  for (uint64_t q : {1, 2, 3, 4, 5})
    ASSERT_TRUE(call("late", q, 100000 * q, v1::GAP_POLICY_FILL).ok());
  ASSERT_TRUE(call("late", 6, 800000, v1::GAP_POLICY_FILL).ok());
  ASSERT_TRUE(r.has_warming_up()) << r.DebugString();
  EXPECT_NE(r.warming_up().gap().find("1 sequence numbers but 3 periods"), std::string::npos)
      << r.DebugString();

  // A period off by more than the tolerance (20%): 130 ms after the last scan.
  for (uint64_t q : {1, 2, 3, 4, 5})
    ASSERT_TRUE(call("odd", q, 100000 * q, v1::GAP_POLICY_FILL).ok());
  ASSERT_TRUE(call("odd", 6, 630000, v1::GAP_POLICY_FILL).ok());
  ASSERT_TRUE(r.has_warming_up()) << r.DebugString();
  // Within it (110 ms) the scans are consecutive.
  for (uint64_t q : {1, 2, 3, 4, 5})
    ASSERT_TRUE(call("ok", q, 100000 * q, v1::GAP_POLICY_FILL).ok());
  ASSERT_TRUE(call("ok", 6, 610000, v1::GAP_POLICY_FILL).ok());
  ASSERT_TRUE(r.has_prediction()) << r.DebugString();
  EXPECT_EQ(r.prediction().filled_inputs(), 0);
}

TEST(Service, PredictRefusesAWindowWithAGap) {
  TestServer s;
  v1::PredictRequest req;
  for (uint64_t q : {1, 2, 3, 5, 6}) *req.add_scans() = PointScan(s.sensor(), "u", q, 0.4 * q);
  grpc::ClientContext ctx;
  v1::PredictResponse r;
  grpc::Status st = s.stub().Predict(&ctx, req, &r);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("consecutive"), std::string::npos) << st.error_message();
  EXPECT_NE(st.error_message().find("scan 4 is missing"), std::string::npos);
  // Consecutive numbers whose timestamps say a scan is missing.
  req.Clear();
  for (uint64_t q : {1, 2, 3, 4, 5}) *req.add_scans() = PointScan(s.sensor(), "u", q, 0.4 * q);
  req.mutable_scans(4)->set_timestamp_us(600000);
  grpc::ClientContext ctx2;
  st = s.stub().Predict(&ctx2, req, &r);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("2 periods"), std::string::npos) << st.error_message();
  req.mutable_scans(4)->set_timestamp_us(500000);
  grpc::ClientContext ctx3;
  EXPECT_TRUE(s.stub().Predict(&ctx3, req, &r).ok());
}

TEST(Service, CompactRangeImagePredictionsHoldTheSamePoints) {
  TestServer s;
  v1::PredictRequest req;
  for (uint64_t i = 0; i < 5; ++i) *req.add_scans() = PointScan(s.sensor(), "car-2", i, 0.3 * i);
  v1::PredictResponse points, compact;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(s.stub().Predict(&ctx, req, &points).ok());
  }
  req.mutable_options()->set_prediction_encoding(v1::PREDICTION_ENCODING_RANGE_IMAGE_U16);
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(s.stub().Predict(&ctx, req, &compact).ok());
  }
  RangeProjector projector = *RangeProjector::Create(s.sensor());
  const int pixels = s.sensor().height * s.sensor().width;
  for (int f = 0; f < 5; ++f) {
    const auto& frame = compact.prediction().frames(f);
    ASSERT_EQ(frame.data().size(), static_cast<size_t>(pixels) * 2);
    std::vector<float> range = *DecodeRangeImageU16(frame.data(), pixels);
    const PointCloud cloud = projector.Reproject(range);
    EXPECT_EQ(cloud.size(), points.prediction().frames(f).point_count());
    EXPECT_EQ(frame.point_count(), cloud.size());
  }
}

TEST(Service, BaselinesAreServedPerRequest) {
  TestServer s;
  for (const char* name : {"identity", "constant_velocity", "ray_tracing"}) {
    v1::PredictRequest req;
    for (uint64_t i = 0; i < 5; ++i) *req.add_scans() = PointScan(s.sensor(), "c", i, 0.5 * i);
    req.mutable_options()->set_predictor(name);
    grpc::ClientContext ctx;
    v1::PredictResponse r;
    grpc::Status st = s.stub().Predict(&ctx, req, &r);
    ASSERT_TRUE(st.ok()) << name << ": " << st.error_message();
    EXPECT_EQ(r.prediction().predictor(), name);
    EXPECT_EQ(r.prediction().frames_size(), 5);
    EXPECT_GT(r.prediction().frames(0).point_count(), 100u);
  }
}

TEST(Service, CloseSessionEndsAPredictNextSession) {
  TestServer s;
  v1::PredictNextResponse r;
  ASSERT_TRUE(CallPredictNext(s, PointScan(s.sensor(), "car-9", 1), &r).ok());
  EXPECT_EQ(s.state().sessions().size(), 1);
  v1::CloseSessionRequest req;
  req.set_sensor_id("car-9");
  v1::CloseSessionResponse resp;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(s.stub().CloseSession(&ctx, req, &resp).ok());
  }
  EXPECT_EQ(resp.scans_accepted(), 1u);
  EXPECT_EQ(s.state().sessions().size(), 0);
  grpc::ClientContext ctx;
  grpc::Status again = s.stub().CloseSession(&ctx, req, &resp);
  EXPECT_EQ(again.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_NE(again.error_message().find("car-9"), std::string::npos);
}

struct BadInput {
  const char* name;
  std::function<void(v1::Scan*)> spoil;
  grpc::StatusCode code;
  const char* message;
};

// A sensor reaching past the wire format's 131.07 m would lose its far returns in every session
// and answer without a word: such a model is refused when the server starts.
TEST(Service, AModelWhoseSensorReachesPastTheWireRangeIsRefusedAtStart) {
  std::unique_ptr<Engine> engine = testing::SmallTestEngine();
  ModelMetadata m = engine->metadata();
  server::ServerMetrics metrics(server::ModelLabels{
      "test", m.sensor.name, "cpu", "fp32", m.network.past_frames, m.network.future_frames()});
  m.sensor.max_range_m = 150.0;
  absl::StatusOr<std::unique_ptr<server::ServiceState>> state =
      server::ServiceState::Create(server::ServiceOptions{}, engine.get(), m, &metrics);
  EXPECT_EQ(state.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(state.status().message().find("150 m"), std::string::npos) << state.status();
  m.sensor.max_range_m = 120.0;
  EXPECT_TRUE(
      server::ServiceState::Create(server::ServiceOptions{}, engine.get(), m, &metrics).ok());
}

TEST(Service, EveryBadInputGetsItsStatusAndMessage) {
  server::ServiceOptions options;
  options.max_points_per_scan = 10000;
  TestServer s(options);
  const int pixels = s.sensor().height * s.sensor().width;
  const std::vector<BadInput> cases = {
      {"empty scan", [](v1::Scan* x) { x->clear_data(); }, grpc::StatusCode::INVALID_ARGUMENT,
       "no points"},
      {"NaN point",
       [](v1::Scan* x) {
         const float nan = std::nanf("");
         std::memcpy(x->mutable_data()->data() + 12 * 7 + 4, &nan, 4);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "point 7 is not finite"},
      {"too many points", [](v1::Scan* x) { x->set_data(std::string(12 * 10001, '\x01')); },
       grpc::StatusCode::INVALID_ARGUMENT, "more than the limit of 10000"},
      {"ragged points", [](v1::Scan* x) { x->mutable_data()->push_back('x'); },
       grpc::StatusCode::INVALID_ARGUMENT, "whole number"},
      {"no encoding", [](v1::Scan* x) { x->set_encoding(v1::SCAN_ENCODING_UNSPECIFIED); },
       grpc::StatusCode::INVALID_ARGUMENT, "encoding is not set"},
      {"unknown encoding", [](v1::Scan* x) { x->set_encoding(static_cast<v1::ScanEncoding>(42)); },
       grpc::StatusCode::INVALID_ARGUMENT, "unknown scan encoding 42"},
      {"range image of the wrong size",
       [pixels](v1::Scan* x) {
         x->set_encoding(v1::SCAN_ENCODING_RANGE_IMAGE_U16);
         x->set_data(std::string(2 * pixels - 2, '\0'));
       },
       grpc::StatusCode::INVALID_ARGUMENT, "bytes, not"},
      {"non-finite float range image",
       [pixels](v1::Scan* x) {
         x->set_encoding(v1::SCAN_ENCODING_RANGE_IMAGE_F32);
         std::string data(4 * pixels, '\0');
         const float inf = INFINITY;
         std::memcpy(data.data() + 40, &inf, 4);
         x->set_data(data);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "pixel 10 is not finite"},
      {"no sensor id", [](v1::Scan* x) { x->clear_sensor_id(); },
       grpc::StatusCode::INVALID_ARGUMENT, "no sensor_id"},
      {"overlong sensor id", [](v1::Scan* x) { x->set_sensor_id(std::string(129, 'a')); },
       grpc::StatusCode::INVALID_ARGUMENT, "more than 128"},
      {"sensor id with odd characters", [](v1::Scan* x) { x->set_sensor_id("a b\n"); },
       grpc::StatusCode::INVALID_ARGUMENT, "may hold only"},
      {"bad pose", [](v1::Scan* x) { x->mutable_pose()->add_matrix(1.0); },
       grpc::StatusCode::INVALID_ARGUMENT, "12 numbers"},
  };
  for (const BadInput& c : cases) {
    v1::Scan scan = PointScan(s.sensor(), "bad", 1);
    c.spoil(&scan);
    v1::PredictNextResponse r;
    grpc::Status st = CallPredictNext(s, scan, &r);
    EXPECT_EQ(st.error_code(), c.code) << c.name;
    EXPECT_NE(st.error_message().find(c.message), std::string::npos)
        << c.name << ": " << st.error_message();
  }
  EXPECT_EQ(s.state().sessions().size(), 0);  // nothing bad opened a session

  v1::PredictNextResponse r;
  grpc::Status unknown = CallPredictNext(s, PointScan(s.sensor(), "x", 1), &r, "magic");
  EXPECT_EQ(unknown.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(unknown.error_message().find("unknown predictor 'magic'"), std::string::npos);

  ASSERT_TRUE(CallPredictNext(s, PointScan(s.sensor(), "x", 5), &r).ok());
  grpc::Status dup = CallPredictNext(s, PointScan(s.sensor(), "x", 5), &r);
  EXPECT_EQ(dup.error_code(), grpc::StatusCode::ALREADY_EXISTS);
  EXPECT_NE(dup.error_message().find("is a duplicate"), std::string::npos);
  grpc::Status old = CallPredictNext(s, PointScan(s.sensor(), "x", 4), &r);
  EXPECT_EQ(old.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(old.error_message().find("out of order"), std::string::npos);
  EXPECT_EQ(CallPredictNext(s, PointScan(s.sensor(), "x", 6), &r).error_code(),
            grpc::StatusCode::OK);  // the session survived

  v1::PredictRequest window;
  *window.add_scans() = PointScan(s.sensor(), "w", 1);
  grpc::ClientContext ctx;
  v1::PredictResponse pr;
  grpc::Status short_window = s.stub().Predict(&ctx, window, &pr);
  EXPECT_EQ(short_window.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(short_window.error_message().find("exactly 5 scans"), std::string::npos);
}

TEST(Service, OverloadGivesResourceExhaustedAndNoCrash) {
  server::ServiceOptions options;
  options.batcher.max_queue_size = 1;
  options.batcher.max_batch_size = 1;
  TestServer s(options);
  v1::PredictRequest req;
  for (uint64_t i = 0; i < 5; ++i) *req.add_scans() = PointScan(s.sensor(), "o", i);
  req.mutable_options()->set_predictor("ray_tracing");
  std::atomic<int> ok{0}, exhausted{0}, other{0};
  std::vector<std::thread> clients;
  for (int c = 0; c < 12; ++c) {
    clients.emplace_back([&] {
      grpc::ClientContext ctx;
      v1::PredictResponse r;
      grpc::Status st = s.stub().Predict(&ctx, req, &r);
      if (st.ok()) {
        ++ok;
      } else if (st.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) {
        ++exhausted;
      } else {
        ++other;
      }
    });
  }
  for (auto& t : clients) t.join();
  EXPECT_GE(ok.load(), 1);
  EXPECT_GE(exhausted.load(), 1);
  EXPECT_EQ(other.load(), 0);
  EXPECT_GE(s.Metric("lidarcast_dropped_total{reason=\"queue_full\"}"), 1.0);
}

TEST(Service, ExpiredDeadlinesAreDroppedBeforeCompute) {
  server::ServiceOptions options;
  options.batcher.max_batch_size = 8;
  options.batcher.max_queue_delay_us = 400000;  // a lone window waits 0.4 s for company
  TestServer s(options);
  v1::PredictRequest req;
  for (uint64_t i = 0; i < 5; ++i) *req.add_scans() = PointScan(s.sensor(), "d", i, 0.5 * i);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(100));
  v1::PredictResponse r;
  EXPECT_EQ(s.stub().Predict(&ctx, req, &r).error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  // The server dropped it before compute (as expired, or as cancelled once gRPC gave up on it).
  const double dropped = std::max(s.Metric("lidarcast_dropped_total{reason=\"expired\"}"), 0.0) +
                         std::max(s.Metric("lidarcast_dropped_total{reason=\"cancelled\"}"), 0.0);
  EXPECT_EQ(dropped, 1.0);
  EXPECT_EQ(s.Metric("lidarcast_batch_size_count"), 0.0);  // nothing was computed
}

}  // namespace
}  // namespace lidarcast
