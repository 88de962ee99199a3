// Scans unlike the model's sensor: flagged on the answer, counted, or refused.
#include "lidarcast/server/sensor_mismatch.h"

#include <gtest/gtest.h>

#include "lidarcast/io/wire_format.h"
#include "synthetic_scan.h"
#include "test_server.h"

namespace lidarcast {
namespace {

using server::FindSensorMismatches;
using server::SensorMismatchMode;
using server::SensorMismatchOptions;

TEST(SensorMismatch, EachThresholdNamesWhatDiffers) {
  const SensorConfig sensor = *SensorPreset("hdl64e");
  SensorMismatchOptions options;
  ScanFit fit;
  fit.points = 100000;  // 0.76 per pixel
  fit.outside_fov = 4000;
  fit.beyond_range = 1000;
  EXPECT_TRUE(FindSensorMismatches(fit, sensor, options).empty());
  fit.outside_fov = 30000;
  fit.beyond_range = 9000;
  auto found = FindSensorMismatches(fit, sensor, options);
  ASSERT_EQ(found.size(), 2u);
  EXPECT_EQ(found[0].reason, "vertical_fov");
  EXPECT_NE(found[0].message.find("30.0% of the scan's points"), std::string::npos);
  EXPECT_NE(found[0].message.find("[-25.0, 3.0] deg"), std::string::npos);
  EXPECT_EQ(found[1].reason, "range");
  EXPECT_NE(found[1].message.find("beyond 85 m"), std::string::npos);
  fit = {};
  fit.points = 219000;  // a 128-beam scan: 1.67 per pixel
  found = FindSensorMismatches(fit, sensor, options);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].reason, "density");
  options.mode = SensorMismatchMode::kOff;
  EXPECT_TRUE(FindSensorMismatches(fit, sensor, options).empty());
  EXPECT_NE(server::DescribeSensorMismatches(found, "m", sensor).find("model 'm' (sensor hdl64e)"),
            std::string::npos);
}

TEST(SensorMismatch, ModesAndOptionsAreChecked) {
  EXPECT_EQ(*server::ParseSensorMismatchMode("refuse"), SensorMismatchMode::kRefuse);
  EXPECT_EQ(*server::ParseSensorMismatchMode("warn"), SensorMismatchMode::kWarn);
  EXPECT_EQ(*server::ParseSensorMismatchMode("off"), SensorMismatchMode::kOff);
  EXPECT_FALSE(server::ParseSensorMismatchMode("loud").ok());
  SensorMismatchOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.max_outside_fov_share = 2;
  EXPECT_FALSE(o.Validate().ok());
}

// A scan of the model's sensor, or of one whose field of view reaches 20 degrees higher.
v1::Scan ScanOf(SensorConfig sensor, const std::string& id, uint64_t sequence, bool wider) {
  if (wider) sensor.fov_up_deg += 20.0;
  testing::SyntheticScanOptions o;
  o.azimuth_steps = sensor.width;
  o.seed = sequence;
  const PointCloud cloud = testing::SyntheticScan(sensor, o);
  v1::Scan scan;
  scan.set_sensor_id(id);
  scan.set_sequence(sequence);
  scan.set_timestamp_us(static_cast<int64_t>(sequence) * 100000);
  scan.set_encoding(v1::SCAN_ENCODING_POINTS_XYZ_F32);
  scan.set_data(EncodePoints(cloud, false));
  return scan;
}

grpc::Status Next(testing::TestServer& s, const v1::Scan& scan, v1::PredictNextResponse* r) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  v1::PredictNextRequest req;
  *req.mutable_scan() = scan;
  return s.stub().PredictNext(&ctx, req, r);
}

TEST(SensorMismatch, AnotherSensorsScansAreAnsweredWithAWarningAndCounted) {
  testing::TestServer s;
  v1::PredictNextResponse r;
  for (uint64_t i = 1; i <= 5; ++i)
    ASSERT_TRUE(Next(s, ScanOf(s.sensor(), "fits", i, false), &r).ok());
  ASSERT_TRUE(r.has_prediction());
  EXPECT_EQ(r.prediction().sensor_mismatch_size(), 0);
  EXPECT_EQ(s.Metric("lidarcast_sensor_mismatch_total"), -1);
  for (uint64_t i = 1; i <= 5; ++i)
    ASSERT_TRUE(Next(s, ScanOf(s.sensor(), "wide", i, true), &r).ok());
  ASSERT_TRUE(r.has_prediction());
  ASSERT_EQ(r.prediction().sensor_mismatch_size(), 1);
  EXPECT_EQ(r.prediction().sensor_mismatch(0).reason(), "vertical_fov");
  EXPECT_NE(r.prediction().sensor_mismatch(0).message().find("vertical field of view"),
            std::string::npos);
  EXPECT_EQ(s.Metric("lidarcast_sensor_mismatch_total"), 5);
  // The stream carries the warning the same way.
  grpc::ClientContext ctx;
  auto stream = s.stub().StreamPredict(&ctx);
  for (uint64_t i = 1; i <= 5; ++i) {
    v1::StreamPredictRequest req;
    *req.mutable_scan() = ScanOf(s.sensor(), "wide-stream", i, true);
    ASSERT_TRUE(stream->Write(req));
  }
  stream->WritesDone();
  v1::StreamPredictResponse answer, last;
  while (stream->Read(&answer)) last = answer;
  ASSERT_TRUE(stream->Finish().ok());
  ASSERT_TRUE(last.has_prediction());
  ASSERT_EQ(last.prediction().sensor_mismatch_size(), 1);
  EXPECT_EQ(last.prediction().sensor_mismatch(0).reason(), "vertical_fov");
}

TEST(SensorMismatch, RefusedWithWhatDiffersWhenTheServerRefuses) {
  server::ServiceOptions options;
  options.sensor_mismatch.mode = SensorMismatchMode::kRefuse;
  testing::TestServer s(options);
  v1::PredictNextResponse r;
  const grpc::Status refused = Next(s, ScanOf(s.sensor(), "wide", 1, true), &r);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(refused.error_message().find("does not fit model"), std::string::npos)
      << refused.error_message();
  EXPECT_NE(refused.error_message().find("vertical field of view"), std::string::npos);
  EXPECT_TRUE(Next(s, ScanOf(s.sensor(), "fits", 1, false), &r).ok());
}

TEST(SensorMismatch, NotMeasuredWhenTheServerIsToldNotTo) {
  server::ServiceOptions options;
  options.sensor_mismatch.mode = SensorMismatchMode::kOff;
  testing::TestServer s(options);
  v1::PredictNextResponse r;
  for (uint64_t i = 1; i <= 5; ++i)
    ASSERT_TRUE(Next(s, ScanOf(s.sensor(), "wide", i, true), &r).ok());
  ASSERT_TRUE(r.has_prediction());
  EXPECT_EQ(r.prediction().sensor_mismatch_size(), 0);
  EXPECT_EQ(s.Metric("lidarcast_sensor_mismatch_total"), -1);
}

}  // namespace
}  // namespace lidarcast
