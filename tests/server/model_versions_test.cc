// A model repository served while it changes: a new version swapped in under load from four
// sensors (no error, no lost, duplicated or re-warmed answer; each answer names its version; the
// old version unloaded once its windows are answered), broken and unlike versions refused while
// the serving one goes on, versions pinned by sessions, per-model batching settings.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <thread>

#include "lidarcast/network/model_file.h"
#include "lidarcast/server/model_repository.h"
#include "model_test_util.h"
#include "test_paths.h"
#include "test_server.h"

namespace lidarcast {
namespace {

namespace fs = std::filesystem;
using testing::PointScan;
using testing::TestServer;
using Stream = grpc::ClientReaderWriter<v1::StreamPredictRequest, v1::StreamPredictResponse>;

class ModelVersionsTest : public testing::TempDirTest {
 protected:
  // DIR/m/VERSION/model.lcm: the small test network with weights of `seed`, written beside and
  // moved in, as a deployment would.
  void WriteVersion(int64_t version, uint64_t seed, int width = 0, const std::string& model = "m",
                    const std::string& sensor = "") {
    ModelMetadata m = testing::SmallMetadata();
    if (width > 0) m.sensor.width = m.network.width = width;
    if (!sensor.empty()) m.sensor.name = sensor;
    TCNet net(m.network);
    testing::RandomizeNet(net, seed);
    const fs::path folder = dir() / "repo" / model / std::to_string(version);
    fs::create_directories(folder);
    ASSERT_TRUE(SaveModel(folder / "model.tmp", m, net).ok());
    fs::rename(folder / "model.tmp", folder / "model.lcm");
  }
  void WriteBroken(int64_t version) {
    const fs::path folder = dir() / "repo" / "m" / std::to_string(version);
    fs::create_directories(folder);
    std::ofstream(folder / "model.lcm") << "not a model";
  }
  server::ServiceOptions Options(const std::string& policy = "latest") {
    server::ServiceOptions o;
    o.repository.dir = (dir() / "repo").string();
    o.repository.policy = *server::ParseVersionPolicy(policy);
    o.housekeeping_period_ms = 20;
    o.warm_up = false;
    return o;
  }
  static v1::ModelInfo Info(TestServer& s) {
    grpc::ClientContext ctx;
    v1::ModelInfo info;
    EXPECT_TRUE(s.stub().GetModelInfo(&ctx, {}, &info).ok());
    return info;
  }
  static std::vector<v1::ModelVersionStatus> VersionList(TestServer& s) {
    const v1::ModelInfo info = Info(s);
    return {info.versions().begin(), info.versions().end()};
  }
  // "version:STATE" for each version ModelInfo lists, default marked with *.
  static std::string Versions(TestServer& s) {
    std::string out;
    for (const v1::ModelVersionStatus& v : VersionList(s)) {
      out += std::to_string(v.version()) + ":" + v1::ModelVersionState_Name(v.state()) +
             (v.is_default() ? "*" : "") + " ";
    }
    return out;
  }
  static bool WaitFor(const std::function<bool()>& done) {
    for (int i = 0; i < 500 && !done(); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return done();
  }
};

struct Answer {
  uint64_t sequence = 0;
  std::string kind;       // prediction, warming_up, error
  std::string predictor;  // of a prediction
  int64_t version = 0;
};

// Streams scans of one sensor, one every `period`: `n` of them, or with `more` until it returns
// false (at most 1000), reading the answers as they come.
std::vector<Answer> StreamScans(TestServer& s, const std::string& sensor, int n,
                                std::chrono::milliseconds period, std::atomic<int>* sent,
                                const v1::SessionOptions& options = {},
                                grpc::Status* status = nullptr,
                                const std::function<bool(int)>& more = nullptr) {
  grpc::ClientContext ctx;
  std::unique_ptr<Stream> stream = s.stub().StreamPredict(&ctx);
  std::vector<Answer> answers;
  std::thread reader([&] {
    v1::StreamPredictResponse r;
    while (stream->Read(&r)) {
      Answer a;
      if (r.has_prediction()) {
        a = {r.prediction().sequence(), "prediction", r.prediction().predictor(),
             r.prediction().model_version()};
      } else if (r.has_warming_up()) {
        a = {r.warming_up().sequence(), "warming_up", "", 0};
      } else {
        a = {r.error().sequence(), "error: " + r.error().message(), "", 0};
      }
      answers.push_back(a);
    }
  });
  for (int i = 0; more ? (i < 1000 && more(i)) : i < n; ++i) {
    v1::StreamPredictRequest req;
    *req.mutable_scan() = PointScan(s.sensor(), sensor, 1 + i, 0.3 * (i % 40));
    if (i == 0) *req.mutable_options() = options;
    if (!stream->Write(req)) break;
    if (sent != nullptr) ++*sent;
    std::this_thread::sleep_for(period);
  }
  stream->WritesDone();
  reader.join();
  const grpc::Status st = stream->Finish();
  if (status != nullptr) *status = st;
  return answers;
}

TEST_F(ModelVersionsTest, ANewVersionIsSwappedInUnderLoadWithoutALostOrRewarmedAnswer) {
  WriteVersion(1, 1);
  // The sensors' scans carry no poses; the session odometry, whose registrations four sensors pay
  // per scan (slow under a sanitizer), is not what this test measures.
  server::ServiceOptions options = Options();
  options.session_odometry = false;
  TestServer s(options);
  EXPECT_EQ(Versions(s), "1:MODEL_VERSION_READY* ");
  constexpr int kSensors = 4;
  // Each sensor streams until 10 of its scans went after the swap (however long loading takes,
  // under a sanitizer too).
  std::atomic<int> sent{0};
  std::atomic<bool> swapped{false};
  std::vector<int> swapped_at(kSensors, -1);
  std::vector<std::vector<Answer>> answers(kSensors);
  std::vector<grpc::Status> status(kSensors);
  std::vector<std::thread> sensors;
  for (int c = 0; c < kSensors; ++c) {
    sensors.emplace_back([&, c] {
      answers[c] = StreamScans(s, "car-" + std::to_string(c), 0, std::chrono::milliseconds(15),
                               &sent, {}, &status[c], [&, c](int i) {
                                 if (swapped.load() && swapped_at[c] < 0) swapped_at[c] = i;
                                 return swapped_at[c] < 0 || i < swapped_at[c] + 10;
                               });
    });
  }
  ASSERT_TRUE(WaitFor([&] { return sent.load() >= kSensors * 12; }));
  WriteVersion(2, 2);
  absl::StatusOr<std::string> changed = s.state().ReloadModels();
  swapped = true;
  ASSERT_TRUE(changed.ok()) << changed.status();
  EXPECT_EQ(*changed, "version 2 loaded, version 2 serving, version 1 unloading");
  for (auto& t : sensors) t.join();

  for (int c = 0; c < kSensors; ++c) {
    ASSERT_TRUE(status[c].ok()) << status[c].error_message();
    const int scans = swapped_at[c] + 10;
    ASSERT_EQ(answers[c].size(), static_cast<size_t>(scans)) << c;
    int64_t seen_version = 0;
    int on_first = 0, on_second = 0;
    for (int i = 0; i < scans; ++i) {
      const Answer& a = answers[c][i];
      ASSERT_EQ(a.sequence, static_cast<uint64_t>(i + 1)) << c;  // each scan once, in order
      if (i < 4) {
        EXPECT_EQ(a.kind, "warming_up");
        continue;
      }
      ASSERT_EQ(a.kind, "prediction") << c << " " << i;  // never re-warmed, never an error
      EXPECT_EQ(a.predictor, "m/" + std::to_string(a.version));
      EXPECT_GE(a.version, seen_version) << "a window after the swap went back to version 1";
      seen_version = a.version;
      (a.version == 1 ? on_first : on_second) += 1;
    }
    EXPECT_GT(on_first, 0) << c;
    EXPECT_GT(on_second, 0) << c;
  }
  // Version 1 is unloaded once its last window is answered.
  EXPECT_TRUE(WaitFor([&] { return Versions(s) == "2:MODEL_VERSION_READY* "; })) << Versions(s);
  EXPECT_TRUE(WaitFor([&] { return s.Metric("lidarcast_model_versions_resident") == 1; }));
  EXPECT_GT(s.Metric("lidarcast_model_predictions_total{model=\"m\",version=\"2\"}"), 0);
  const v1::ModelInfo info = Info(s);
  EXPECT_EQ(info.model_repository(), (dir() / "repo").string());
  EXPECT_EQ(info.model_path(), (dir() / "repo/m/2/model.lcm").string());
}

TEST_F(ModelVersionsTest, BrokenAndUnlikeVersionsAreRefusedWhileTheServingOneGoesOn) {
  WriteVersion(1, 1);
  TestServer s(Options());
  WriteBroken(2);
  absl::StatusOr<std::string> changed = s.state().ReloadModels();
  ASSERT_TRUE(changed.ok()) << changed.status();
  EXPECT_EQ(*changed, "version 2 refused");
  EXPECT_EQ(Versions(s), "1:MODEL_VERSION_READY* 2:MODEL_VERSION_FAILED ");
  for (const v1::ModelVersionStatus& v : VersionList(s)) {
    if (v.version() == 2) {
      EXPECT_FALSE(v.reason().empty());
    }
  }
  // Not tried again until the file changes.
  EXPECT_EQ(*s.state().ReloadModels(), "");
  std::vector<Answer> answers = StreamScans(s, "car-1", 7, std::chrono::milliseconds(0), nullptr);
  ASSERT_EQ(answers.size(), 7u);
  EXPECT_EQ(answers[6].predictor, "m/1");

  // A version for another sensor size would not fit the sessions' scans: refused, with why.
  fs::remove_all(dir() / "repo/m/2");
  WriteVersion(3, 3, /*width=*/64);
  EXPECT_EQ(*s.state().ReloadModels(), "version 3 refused");
  for (const v1::ModelVersionStatus& v : VersionList(s)) {
    if (v.version() == 3) {
      EXPECT_EQ(v.state(), v1::MODEL_VERSION_FAILED);
      EXPECT_NE(v.reason().find("sensor"), std::string::npos) << v.reason();
    }
  }
  answers = StreamScans(s, "car-2", 6, std::chrono::milliseconds(0), nullptr);
  ASSERT_EQ(answers.size(), 6u);
  EXPECT_EQ(answers[5].predictor, "m/1");
  // Once fixed, the same version number loads.
  fs::remove_all(dir() / "repo/m/3");
  WriteVersion(3, 3);
  EXPECT_EQ(*s.state().ReloadModels(), "version 3 loaded, version 3 serving, version 1 unloading");
}

// A roll-back while the old version still finishes its windows keeps that version loaded.
TEST_F(ModelVersionsTest, ARollBackBeforeTheOldVersionIsUnloadedServesItAgain) {
  WriteVersion(1, 1);
  server::ServiceOptions options = Options();
  options.housekeeping_period_ms = 60000;  // nothing is unloaded during the test
  TestServer s(options);
  WriteVersion(2, 2);
  EXPECT_EQ(*s.state().ReloadModels(), "version 2 loaded, version 2 serving, version 1 unloading");
  EXPECT_EQ(Versions(s), "1:MODEL_VERSION_UNLOADING 2:MODEL_VERSION_READY* ");
  fs::remove_all(dir() / "repo/m/2");
  EXPECT_EQ(*s.state().ReloadModels(), "version 1 kept, version 1 serving, version 2 unloading");
  EXPECT_EQ(Versions(s), "1:MODEL_VERSION_READY* 2:MODEL_VERSION_UNLOADING ");
  const std::vector<Answer> answers =
      StreamScans(s, "car-1", 6, std::chrono::milliseconds(0), nullptr);
  ASSERT_EQ(answers.size(), 6u);
  EXPECT_EQ(answers[5].predictor, "m/1");
}

TEST_F(ModelVersionsTest, SessionsMayPinAVersionThePolicyServes) {
  WriteVersion(1, 1);
  WriteVersion(2, 2);
  std::ofstream(dir() / "repo/m/config.json") << R"({"max_batch_size": 2})";
  TestServer s(Options("all"));
  EXPECT_EQ(Versions(s), "1:MODEL_VERSION_READY 2:MODEL_VERSION_READY* ");
  for (const v1::ModelVersionStatus& v : VersionList(s)) EXPECT_EQ(v.max_batch_size(), 2);
  v1::SessionOptions pinned;
  pinned.set_model("m");
  pinned.set_model_version(1);
  std::vector<Answer> answers =
      StreamScans(s, "car-1", 6, std::chrono::milliseconds(0), nullptr, pinned);
  ASSERT_EQ(answers.size(), 6u);
  EXPECT_EQ(answers[5].predictor, "m/1");
  answers = StreamScans(s, "car-2", 6, std::chrono::milliseconds(0), nullptr);
  EXPECT_EQ(answers[5].predictor, "m/2");
  // The same window, two versions: different weights, different answers.
  v1::PredictRequest req;
  for (int i = 0; i < 5; ++i) *req.add_scans() = PointScan(s.sensor(), "car-3", 1 + i, 0.3 * i);
  v1::PredictResponse one, two;
  *req.mutable_options() = pinned;
  grpc::ClientContext c1, c2;
  ASSERT_TRUE(s.stub().Predict(&c1, req, &one).ok());
  req.mutable_options()->set_model_version(2);
  ASSERT_TRUE(s.stub().Predict(&c2, req, &two).ok());
  EXPECT_EQ(one.prediction().model_version(), 1);
  EXPECT_EQ(two.prediction().model_version(), 2);
  EXPECT_NE(one.prediction().frames(0).data(), two.prediction().frames(0).data());

  for (const auto& [model, version] :
       std::vector<std::pair<std::string, int64_t>>{{"m", 7}, {"other", 0}}) {
    v1::SessionOptions bad;
    bad.set_model(model);
    bad.set_model_version(version);
    grpc::Status st;
    answers = StreamScans(s, "car-4", 2, std::chrono::milliseconds(0), nullptr, bad, &st);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::NOT_FOUND) << model << " " << version;
  }
  v1::SessionOptions baseline;
  baseline.set_predictor("ray_tracing");
  baseline.set_model_version(1);
  grpc::Status st;
  StreamScans(s, "car-5", 1, std::chrono::milliseconds(0), nullptr, baseline, &st);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

// Two models of different sensors in one server: a session names its model, or its sensor, or
// gets the default; each is decoded, batched and answered with its own model's geometry.
TEST_F(ModelVersionsTest, TwoModelsOfDifferentSensorsAreServedEachToItsOwnSessions) {
  WriteVersion(1, 1, 0, "a");
  WriteVersion(1, 2, 64, "b", "small-64");
  server::ServiceOptions options = Options();
  options.repository.model = "a";
  TestServer s(options);
  ASSERT_EQ(s.state().models().size(), 2);
  const v1::ModelInfo info = Info(s);
  EXPECT_EQ(info.sensor().width(), 128);  // the default model's
  ASSERT_EQ(info.versions_size(), 2);
  EXPECT_EQ(info.versions(0).name(), "a");
  EXPECT_EQ(info.versions(1).name(), "b");
  EXPECT_EQ(info.versions(1).sensor().width(), 64);
  EXPECT_EQ(info.versions(1).sensor().name(), "small-64");
  EXPECT_TRUE(info.versions(1).is_default());  // b's default version

  // Scans of the 64-column sensor, sent as range images of its size.
  SensorConfig narrow = s.sensor();
  narrow.width = 64;
  narrow.name = "small-64";
  const auto range_scans = [](const SensorConfig& sensor, const std::string& id) {
    std::vector<v1::Scan> scans;
    for (int i = 0; i < 6; ++i) {
      v1::Scan scan = PointScan(sensor, id, 1 + i, 0.3 * i);
      scans.push_back(scan);
    }
    return scans;
  };
  struct Case {
    std::string sensor_id, model, sensor, predictor;
    int width;
  };
  const std::vector<Case> cases = {{"by-name", "b", "", "", 64},
                                   {"by-sensor", "", "small-64", "", 64},
                                   {"default", "", "", "", 128},
                                   {"b-baseline", "b", "", "ray_tracing", 64}};
  std::vector<std::thread> threads;
  std::vector<std::vector<v1::StreamPredictResponse>> answers(cases.size());
  for (size_t c = 0; c < cases.size(); ++c) {
    threads.emplace_back([&, c] {
      grpc::ClientContext ctx;
      std::unique_ptr<Stream> stream = s.stub().StreamPredict(&ctx);
      const SensorConfig& sensor = cases[c].width == 64 ? narrow : s.sensor();
      const std::vector<v1::Scan> scans = range_scans(sensor, cases[c].sensor_id);
      for (size_t i = 0; i < scans.size(); ++i) {
        v1::StreamPredictRequest req;
        *req.mutable_scan() = scans[i];
        if (i == 0) {
          req.mutable_options()->set_model(cases[c].model);
          req.mutable_options()->set_sensor(cases[c].sensor);
          req.mutable_options()->set_predictor(cases[c].predictor);
          req.mutable_options()->set_prediction_encoding(v1::PREDICTION_ENCODING_RANGE_IMAGE_U16);
        }
        stream->Write(req);
      }
      stream->WritesDone();
      v1::StreamPredictResponse r;
      while (stream->Read(&r)) answers[c].push_back(r);
      EXPECT_TRUE(stream->Finish().ok()) << cases[c].sensor_id;
    });
  }
  for (auto& t : threads) t.join();
  for (size_t c = 0; c < cases.size(); ++c) {
    ASSERT_EQ(answers[c].size(), 6u) << cases[c].sensor_id;
    const v1::StreamPredictResponse& last = answers[c][5];
    ASSERT_TRUE(last.has_prediction()) << cases[c].sensor_id << ": " << last.DebugString();
    const v1::Prediction& p = last.prediction();
    // A range image of its own model's sensor: 16 rows x width columns of uint16.
    EXPECT_EQ(p.frames(0).data().size(), 16u * cases[c].width * 2) << cases[c].sensor_id;
    if (cases[c].predictor.empty()) {
      EXPECT_EQ(p.predictor(), (cases[c].width == 64 ? "b/1" : "a/1")) << cases[c].sensor_id;
    } else {
      EXPECT_EQ(p.predictor(), "ray_tracing");
      EXPECT_EQ(p.model_version(), 0);
    }
  }
  EXPECT_GT(s.Metric("lidarcast_model_predictions_total{model=\"b\",version=\"1\"}"), 0);
  EXPECT_GT(s.Metric("lidarcast_inference_seconds_count{predictor=\"model@b/1\"}"), 0);

  // A sensor no model is for, and a PredictNext session that changes model, are refused.
  grpc::Status st;
  v1::SessionOptions unknown;
  unknown.set_sensor("os1-128");
  StreamScans(s, "car-x", 1, std::chrono::milliseconds(0), nullptr, unknown, &st);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_NE(st.error_message().find("a (small), b (small-64)"), std::string::npos)
      << st.error_message();
  v1::PredictNextRequest next;
  *next.mutable_scan() = PointScan(s.sensor(), "switcher", 1);
  v1::PredictNextResponse out;
  grpc::ClientContext c1;
  ASSERT_TRUE(s.stub().PredictNext(&c1, next, &out).ok());
  next.mutable_options()->set_model("b");
  *next.mutable_scan() = PointScan(narrow, "switcher", 2);
  grpc::ClientContext c2;
  EXPECT_EQ(s.stub().PredictNext(&c2, next, &out).error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);
  // Each model's versions reload on their own.
  WriteVersion(2, 3, 64, "b", "small-64");
  EXPECT_EQ(*s.state().ReloadModels(),
            "b: version 2 loaded, version 2 serving, version 1 unloading");
}

TEST(ModelRepositoryTest, PoliciesPickVersionsAndConfigsAreChecked) {
  const fs::path dir = fs::temp_directory_path() / ("lidarcast_repo_" + std::to_string(getpid()));
  fs::remove_all(dir);
  for (const char* v : {"1", "2", "10", "x", "0"}) {
    fs::create_directories(dir / "a" / v);
    std::ofstream(dir / "a" / v / "model.lcm") << "m";
  }
  fs::create_directories(dir / "a" / "3");  // no model.lcm yet: skipped
  fs::create_directories(dir / "b" / "1");
  std::ofstream(dir / "b" / "1" / "model.lcm") << "m";
  std::ofstream(dir / "b" / "config.json") << R"({"max_batch_size": 0})";
  const auto versions = [&](const std::string& policy, size_t model) {
    auto scanned = server::ScanModelRepository(dir, *server::ParseVersionPolicy(policy));
    std::string out;
    for (const auto& v : scanned->at(model).versions) out += std::to_string(v.version) + " ";
    return out;
  };
  EXPECT_EQ(versions("latest", 0), "10 ");
  EXPECT_EQ(versions("all", 0), "1 2 10 ");
  EXPECT_EQ(versions("specific:2,10,4", 0), "2 10 ");
  auto scanned = server::ScanModelRepository(dir, {});
  ASSERT_TRUE(scanned.ok());
  ASSERT_EQ(scanned->size(), 2u);
  EXPECT_EQ((*scanned)[1].name, "b");
  EXPECT_NE((*scanned)[1].config_error.find("max_batch_size must be 1 to 256"), std::string::npos);
  EXPECT_FALSE(server::ParseVersionPolicy("newest").ok());
  EXPECT_FALSE(server::ParseVersionPolicy("specific:1,x").ok());
  EXPECT_FALSE(server::ScanModelRepository(dir / "nope", {}).ok());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lidarcast
