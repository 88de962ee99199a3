#include "lidarcast/server/model_registry.h"

#include <gtest/gtest.h>

#include "lidarcast/predict/engine.h"
#include "lidarcast/server/scan_codec.h"
#include "model_test_util.h"
#include "test_server.h"

namespace lidarcast::server {
namespace {

class ModelRegistryTest : public ::testing::Test {
 protected:
  ModelRegistryTest()
      : metrics_(ModelLabels{"test", "small", "cpu", "fp32", 5, 5}),
        batcher_(BatcherOptions{}, &metrics_) {
    options_.warm_up = false;
  }
  ~ModelRegistryTest() override { batcher_.Stop(); }

  ServiceOptions options_;
  ServerMetrics metrics_;
  Batcher batcher_;
};

TEST_F(ModelRegistryTest, WithoutANetworkServesTheBaselinesOnly) {
  absl::StatusOr<std::unique_ptr<ModelRegistry>> registry =
      ModelRegistry::Create(options_, nullptr, testing::SmallMetadata(), nullptr, &batcher_);
  ASSERT_TRUE(registry.ok()) << registry.status();
  const ModelRegistry& r = **registry;
  ASSERT_EQ(r.size(), 1);
  EXPECT_EQ(r.predictors(),
            (std::vector<std::string>{"constant_velocity", "ray_tracing", "identity"}));
  EXPECT_FALSE(r.Serves(0, kNetworkPredictor));
  EXPECT_TRUE(r.Serves(0, "ray_tracing"));
  EXPECT_FALSE(r.Serves(0, "magic"));
  EXPECT_EQ(r.Resolve(0, "", 0).status().code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(r.model(0).period_us(), 100000);  // the preset's 10 Hz
}

TEST_F(ModelRegistryTest, FindsAModelByNameOrSensorAndSaysWhatItServesOtherwise) {
  options_.model_path = "/models/small-net.lcm";
  std::unique_ptr<Engine> engine = testing::SmallTestEngine();
  absl::StatusOr<std::unique_ptr<ModelRegistry>> registry =
      ModelRegistry::Create(options_, engine.get(), engine->metadata(), nullptr, &batcher_);
  ASSERT_TRUE(registry.ok()) << registry.status();
  const ModelRegistry& r = **registry;
  EXPECT_EQ(*r.Find("", ""), 0);
  EXPECT_EQ(*r.Find("small-net", ""), 0);  // named after its file
  EXPECT_EQ(*r.Find("", "small"), 0);
  absl::StatusOr<int> missing = r.Find("", "vlp16");
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("no model for the sensor 'vlp16'"), std::string::npos)
      << missing.status();
  EXPECT_NE(missing.status().message().find("small-net (small)"), std::string::npos)
      << missing.status();
  EXPECT_TRUE(r.Serves(0, kNetworkPredictor));
  EXPECT_EQ(r.predictors().front(), kNetworkPredictor);
  absl::StatusOr<std::shared_ptr<const ModelVersion>> version = r.Resolve(0, "", 0);
  ASSERT_TRUE(version.ok()) << version.status();
  EXPECT_EQ((*version)->version, 1);
  EXPECT_EQ(r.Resolve(0, "", 2).status().code(), absl::StatusCode::kNotFound);

  v1::ModelInfo info;
  r.FillModelInfo(&info);
  EXPECT_EQ(info.sensor().name(), "small");
  EXPECT_EQ(info.versions_size(), 1);
  EXPECT_EQ(info.predictors(0), kNetworkPredictor);
  EXPECT_EQ(info.period_us(), 100000);
}

TEST(PredictorName, TheModelsNetworkIsTheDefaultAndTcnetNamesItToo) {
  EXPECT_EQ(PredictorName(""), kNetworkPredictor);
  EXPECT_EQ(PredictorName("tcnet"), kNetworkPredictor);
  EXPECT_EQ(PredictorName("model"), kNetworkPredictor);
  EXPECT_EQ(PredictorName("ray_tracing"), "ray_tracing");
}

TEST_F(ModelRegistryTest, RefusesAModelItCannotServe) {
  ModelMetadata m = testing::SmallMetadata();
  m.sensor.height += 1;  // unlike the network's input
  EXPECT_FALSE(ModelRegistry::Create(options_, nullptr, m, nullptr, &batcher_).ok());
}

}  // namespace
}  // namespace lidarcast::server
