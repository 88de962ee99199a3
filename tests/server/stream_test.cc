// StreamPredict over a real gRPC channel: one answer per scan, in order; batching across
// streams; latest-wins; sensor take-over.
#include <gtest/gtest.h>

#include <thread>

#include "test_server.h"

namespace lidarcast {
namespace {

using testing::PointScan;
using testing::TestServer;
using Stream = grpc::ClientReaderWriter<v1::StreamPredictRequest, v1::StreamPredictResponse>;

std::vector<v1::StreamPredictResponse> RunStream(TestServer& s, const std::vector<v1::Scan>& scans,
                                                 const v1::SessionOptions& options = {},
                                                 grpc::Status* status = nullptr) {
  grpc::ClientContext ctx;
  std::unique_ptr<Stream> stream = s.stub().StreamPredict(&ctx);
  for (size_t i = 0; i < scans.size(); ++i) {
    v1::StreamPredictRequest req;
    *req.mutable_scan() = scans[i];
    if (i == 0) *req.mutable_options() = options;
    if (!stream->Write(req)) break;
  }
  stream->WritesDone();
  std::vector<v1::StreamPredictResponse> answers;
  v1::StreamPredictResponse r;
  while (stream->Read(&r)) answers.push_back(r);
  grpc::Status st = stream->Finish();
  if (status) *status = st;
  return answers;
}

uint64_t SequenceOf(const v1::StreamPredictResponse& r) {
  if (r.has_prediction()) return r.prediction().sequence();
  if (r.has_error()) return r.error().sequence();
  return r.warming_up().sequence();
}

std::vector<v1::Scan> Drive(const SensorConfig& sensor, const std::string& id, int n) {
  std::vector<v1::Scan> scans;
  for (int i = 0; i < n; ++i) scans.push_back(PointScan(sensor, id, 1 + i, 0.4 * i));
  return scans;
}

TEST(Stream, AnswersEveryScanOnceInOrderWithPredictionsOncePIn) {
  TestServer s;
  grpc::Status st;
  const auto scans = Drive(s.sensor(), "car-1", 8);
  const auto answers = RunStream(s, scans, {}, &st);
  ASSERT_TRUE(st.ok()) << st.error_message();
  ASSERT_EQ(answers.size(), 8u);
  for (size_t i = 0; i < 8; ++i) {
    EXPECT_EQ(SequenceOf(answers[i]), i + 1);
    if (i < 4) {
      EXPECT_TRUE(answers[i].has_warming_up());
    } else {
      ASSERT_TRUE(answers[i].has_prediction()) << answers[i].DebugString();
      EXPECT_EQ(answers[i].prediction().frames_size(), 5);
    }
  }
  // The stream's prediction for scan 8 is the stateless one for the window of scans 4-8.
  v1::PredictRequest req;
  for (int i = 3; i < 8; ++i) *req.add_scans() = scans[i];
  grpc::ClientContext ctx;
  v1::PredictResponse offline;
  ASSERT_TRUE(s.stub().Predict(&ctx, req, &offline).ok());
  for (int f = 0; f < 5; ++f) {
    EXPECT_EQ(answers[7].prediction().frames(f).data(), offline.prediction().frames(f).data());
  }
  EXPECT_EQ(s.state().sessions().size(), 0);  // the stream's session ended with it
}

TEST(Stream, ConcurrentStreamsAreBatchedAndGetOnlyTheirOwnPredictions) {
  server::ServiceOptions options;
  options.batcher.max_batch_size = 8;
  options.batcher.max_queue_delay_us = 100000;
  TestServer s(options);
  constexpr int kStreams = 4;
  std::vector<std::vector<v1::StreamPredictResponse>> answers(kStreams);
  std::vector<std::thread> clients;
  for (int c = 0; c < kStreams; ++c) {
    clients.emplace_back(
        [&, c] { answers[c] = RunStream(s, Drive(s.sensor(), "sensor-" + std::to_string(c), 7)); });
  }
  for (auto& t : clients) t.join();
  for (int c = 0; c < kStreams; ++c) {
    ASSERT_EQ(answers[c].size(), 7u);
    for (size_t i = 4; i < 7; ++i) {
      ASSERT_TRUE(answers[c][i].has_prediction()) << answers[c][i].DebugString();
      EXPECT_EQ(answers[c][i].prediction().sensor_id(), "sensor-" + std::to_string(c));
      EXPECT_EQ(answers[c][i].prediction().sequence(), i + 1);
    }
  }
  const double batches = s.Metric("lidarcast_batch_size_count");
  const double windows = s.Metric("lidarcast_batch_size_sum");
  EXPECT_EQ(windows, kStreams * 3.0);
  EXPECT_LT(batches, windows);  // at least one batch held windows of several sensors
}

TEST(Stream, AScanOfAnotherSensorIsRejectedAndTheSessionGoesOn) {
  TestServer s;
  auto scans = Drive(s.sensor(), "car-1", 6);
  scans[2].set_sensor_id("car-2");
  const auto answers = RunStream(s, scans);
  ASSERT_EQ(answers.size(), 6u);
  ASSERT_TRUE(answers[2].has_error());
  EXPECT_EQ(answers[2].error().code(), static_cast<int>(grpc::StatusCode::INVALID_ARGUMENT));
  EXPECT_NE(answers[2].error().message().find("session of sensor 'car-1'"), std::string::npos);
  EXPECT_TRUE(answers[4].has_warming_up());  // scans 1, 2, 4, 5 in: one more needed
  EXPECT_TRUE(answers[5].has_prediction());
}

TEST(Stream, BadOptionsEndTheStreamWithTheirStatus) {
  TestServer s;
  v1::SessionOptions options;
  options.set_predictor("oracle");
  grpc::Status st;
  const auto answers = RunStream(s, Drive(s.sensor(), "car-1", 3), options, &st);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("unknown predictor 'oracle'"), std::string::npos);
  ASSERT_GE(answers.size(), 1u);
  EXPECT_TRUE(answers[0].has_error());
}

TEST(Stream, LatestWinsAnswersSupersededWindowsWithAborted) {
  server::ServiceOptions options;
  options.batcher.max_batch_size = 8;
  options.batcher.max_queue_delay_us = 300000;
  TestServer s(options);
  v1::SessionOptions latest;
  latest.set_latest_wins(true);
  const auto answers = RunStream(s, Drive(s.sensor(), "car-1", 8), latest);
  ASSERT_EQ(answers.size(), 8u);
  int aborted = 0, predicted = 0;
  for (size_t i = 4; i < 8; ++i) {
    EXPECT_EQ(SequenceOf(answers[i]), i + 1);
    if (answers[i].has_error()) {
      EXPECT_EQ(answers[i].error().code(), static_cast<int>(grpc::StatusCode::ABORTED));
      ++aborted;
    } else {
      ++predicted;
    }
  }
  EXPECT_GE(aborted, 1);
  EXPECT_TRUE(answers[7].has_prediction());  // the newest is always computed
  EXPECT_EQ(aborted + predicted, 4);
}

TEST(Stream, ANewStreamOfTheSameSensorTakesItsSessionOver) {
  TestServer s;
  grpc::ClientContext ctx1;
  std::unique_ptr<Stream> first = s.stub().StreamPredict(&ctx1);
  const auto scans = Drive(s.sensor(), "car-1", 3);
  v1::StreamPredictRequest req;
  *req.mutable_scan() = scans[0];
  ASSERT_TRUE(first->Write(req));
  v1::StreamPredictResponse r;
  ASSERT_TRUE(first->Read(&r));
  EXPECT_TRUE(r.has_warming_up());

  const auto second = RunStream(s, Drive(s.sensor(), "car-1", 2));
  ASSERT_EQ(second.size(), 2u);
  EXPECT_TRUE(second[1].has_warming_up());

  *req.mutable_scan() = scans[1];
  ASSERT_TRUE(first->Write(req));
  ASSERT_TRUE(first->Read(&r));
  ASSERT_TRUE(r.has_error());
  EXPECT_EQ(r.error().code(), static_cast<int>(grpc::StatusCode::FAILED_PRECONDITION));
  first->WritesDone();
  EXPECT_TRUE(first->Finish().ok());
}

}  // namespace
}  // namespace lidarcast
