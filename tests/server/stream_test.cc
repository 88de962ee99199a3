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
  // Scan 3 never entered the session: for it, scan 3 is lost, and the window starts again.
  ASSERT_TRUE(answers[3].has_warming_up()) << answers[3].DebugString();
  EXPECT_EQ(answers[3].warming_up().missing_scans(), 1);
  EXPECT_EQ(answers[3].warming_up().gap(), "scan 3 is missing");
  EXPECT_EQ(answers[5].warming_up().scans_needed(), 2);
}

// The drive: scans 1-5, 9, 10, 30, 100 ms apart per sequence step.
std::vector<v1::Scan> LossyDrive(const SensorConfig& sensor) {
  std::vector<v1::Scan> scans;
  for (uint64_t q : {1, 2, 3, 4, 5, 9, 10, 30})
    scans.push_back(PointScan(sensor, "car-1", q, 0.4 * q));
  return scans;
}

TEST(StreamGaps, RewarmAnswersWarmingUpAfterEachGapUntilPConsecutiveScans) {
  TestServer s;
  auto scans = LossyDrive(s.sensor());
  for (uint64_t q = 31; q <= 35; ++q) scans.push_back(PointScan(s.sensor(), "car-1", q, 0.4 * q));
  const auto answers = RunStream(s, scans);
  ASSERT_EQ(answers.size(), scans.size());
  ASSERT_TRUE(answers[4].has_prediction());  // scans 1-5
  EXPECT_EQ(answers[4].prediction().filled_inputs(), 0);
  EXPECT_EQ(answers[4].prediction().period_us(), 100000);
  for (int f = 0; f < 5; ++f) {
    EXPECT_EQ(answers[4].prediction().frames(f).timestamp_us(), 500000 + (f + 1) * 100000);
  }
  ASSERT_TRUE(answers[5].has_warming_up()) << answers[5].DebugString();  // 9: 6-8 lost
  EXPECT_EQ(answers[5].warming_up().missing_scans(), 3);
  EXPECT_EQ(answers[5].warming_up().gap(), "scans 6 to 8 are missing");
  EXPECT_EQ(answers[5].warming_up().scans_needed(), 4);
  ASSERT_TRUE(answers[6].has_warming_up());  // 10
  EXPECT_EQ(answers[6].warming_up().missing_scans(), 0);
  ASSERT_TRUE(answers[7].has_warming_up());  // 30: 11-29 lost
  EXPECT_EQ(answers[7].warming_up().missing_scans(), 19);
  for (size_t i = 8; i < 11; ++i) EXPECT_TRUE(answers[i].has_warming_up()) << i;
  ASSERT_TRUE(answers[11].has_prediction());  // scans 30-34
  EXPECT_EQ(answers[11].prediction().sequence(), 34u);
  EXPECT_EQ(s.Metric("lidarcast_scan_gaps_total{outcome=\"rewarmed\"}"), 2.0);
  EXPECT_EQ(s.Metric("lidarcast_missing_scans_total"), 22.0);
}

TEST(StreamGaps, FillPredictsAcrossShortGapsAndSaysHowManyInputsWereFilled) {
  TestServer s;
  auto scans = Drive(s.sensor(), "car-1", 6);
  for (uint64_t q : {8, 9, 13}) scans.push_back(PointScan(s.sensor(), "car-1", q, 0.4 * q));
  v1::SessionOptions options;
  options.set_gap_policy(v1::GAP_POLICY_FILL);
  const auto answers = RunStream(s, scans, options);
  ASSERT_EQ(answers.size(), 9u);
  ASSERT_TRUE(answers[5].has_prediction());  // scans 2-6
  // Scan 8: scan 7 is filled (from the answer to 6 when it was back in time, else empty).
  ASSERT_TRUE(answers[6].has_prediction()) << answers[6].DebugString();
  EXPECT_EQ(answers[6].prediction().filled_inputs(), 1);
  ASSERT_TRUE(answers[7].has_prediction());  // 9: 5, 6, [7], 8, 9
  EXPECT_EQ(answers[7].prediction().filled_inputs(), 1);
  // Scan 13: 10-12 lost, 3 of P-1 = 4 at most: filled; the window is 9, [10, 11, 12], 13.
  ASSERT_TRUE(answers[8].has_prediction()) << answers[8].DebugString();
  EXPECT_EQ(answers[8].prediction().filled_inputs(), 3);
  EXPECT_EQ(s.Metric("lidarcast_scan_gaps_total{outcome=\"filled\"}"), 2.0);
}

TEST(StreamGaps, TimestampGapsAndAPeriodOptionAreHonoured) {
  TestServer s;
  // At 20 Hz (period 50 ms) the drive's 100 ms steps each hide a lost scan.
  v1::SessionOptions fast;
  fast.set_period_us(50000);
  auto answers = RunStream(s, Drive(s.sensor(), "car-1", 6), fast);
  ASSERT_EQ(answers.size(), 6u);
  for (const auto& a : answers) ASSERT_TRUE(a.has_warming_up()) << a.DebugString();
  EXPECT_NE(answers[5].warming_up().gap().find("1 sequence numbers but 2 periods"),
            std::string::npos)
      << answers[5].DebugString();
  // A timestamp that goes back restarts the window.
  auto scans = Drive(s.sensor(), "car-2", 7);
  scans[5].set_timestamp_us(scans[4].timestamp_us() - 1000);
  answers = RunStream(s, scans);
  ASSERT_TRUE(answers[4].has_prediction());
  ASSERT_TRUE(answers[5].has_warming_up());
  EXPECT_NE(answers[5].warming_up().gap().find("1.0 ms before"), std::string::npos);
  EXPECT_TRUE(answers[6].has_warming_up());
  // A period out of range is refused with the stream.
  v1::SessionOptions bad;
  bad.set_period_us(5);
  grpc::Status st;
  RunStream(s, Drive(s.sensor(), "car-3", 2), bad, &st);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("period_us"), std::string::npos);
}

TEST(StreamGaps, UnderFillOnlyGapsWhereSequenceAndTimeAgreeAreFilled) {
  TestServer s;
  v1::SessionOptions options;
  options.set_gap_policy(v1::GAP_POLICY_FILL);
  // Scan 7 lost, and the timestamps agree (two periods from 6 to 8): filled.
  auto scans = Drive(s.sensor(), "car-1", 6);
  scans.push_back(PointScan(s.sensor(), "car-1", 8, 3.2));
  auto answers = RunStream(s, scans, options);
  ASSERT_EQ(answers.size(), 7u);
  ASSERT_TRUE(answers[6].has_prediction()) << answers[6].DebugString();
  EXPECT_EQ(answers[6].prediction().filled_inputs(), 1);
  // Consecutive sequence numbers two periods apart: where the lost scan stood is not certain,
  // so the window starts again even under fill.
  scans = Drive(s.sensor(), "car-2", 7);
  scans[6].set_timestamp_us(scans[5].timestamp_us() + 200000);
  answers = RunStream(s, scans, options);
  ASSERT_EQ(answers.size(), 7u);
  ASSERT_TRUE(answers[5].has_prediction());
  ASSERT_TRUE(answers[6].has_warming_up()) << answers[6].DebugString();
  EXPECT_NE(answers[6].warming_up().gap().find("1 sequence numbers but 2 periods"),
            std::string::npos)
      << answers[6].DebugString();
  // A timestamp going back is never filled.
  scans = Drive(s.sensor(), "car-3", 7);
  scans[6].set_timestamp_us(scans[5].timestamp_us() - 1000);
  answers = RunStream(s, scans, options);
  ASSERT_TRUE(answers[6].has_warming_up()) << answers[6].DebugString();
  EXPECT_NE(answers[6].warming_up().gap().find("before"), std::string::npos);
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
