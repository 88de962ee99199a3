#include "lidarcast/model/model_metadata.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "model_test_util.h"

namespace lidarcast {
namespace {

ModelMetadata Metadata() {
  ModelMetadata m;
  m.network = SmallNetworkConfig();
  m.sensor = *SensorPreset("hdl64e");
  m.sensor.height = m.network.height;
  m.sensor.width = m.network.width;
  m.provenance.data = "town seeds 0-9";
  m.provenance.epochs = 12;
  return m;
}

TEST(ModelMetadata, JsonRoundTrip) {
  absl::StatusOr<ModelMetadata> back = ModelMetadataFromJson(ModelMetadataToJson(Metadata()), "m");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->provenance.data, "town seeds 0-9");
  EXPECT_EQ(back->provenance.epochs, 12);
  EXPECT_EQ(back->network.height, Metadata().network.height);
  EXPECT_TRUE(CheckConsistent(*back).ok());
}

// Before, a provenance field of another type threw nlohmann's type_error out of LoadModel.
TEST(ModelMetadata, AProvenanceOfTheWrongShapeIsAnErrorNotAnException) {
  const nlohmann::json good = nlohmann::json::parse(ModelMetadataToJson(Metadata()));
  for (const auto& [key, value] : std::vector<std::pair<std::string, nlohmann::json>>{
           {"data", 3}, {"epochs", "many"}, {"epochs", -1}, {"epochs", 1e12}, {"notes", {1, 2}}}) {
    nlohmann::json bad = good;
    bad["provenance"][key] = value;
    absl::StatusOr<ModelMetadata> m = ModelMetadataFromJson(bad.dump(), "m.lcm");
    EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument) << key << " = " << value;
    EXPECT_NE(m.status().message().find("m.lcm: "), std::string::npos);
  }
  nlohmann::json not_object = good;
  not_object["provenance"] = "town";
  EXPECT_EQ(ModelMetadataFromJson(not_object.dump(), "m").status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ModelMetadataFromJson("[1, 2]", "m").status().code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(ModelMetadataFromJson("{", "m").status().code(), absl::StatusCode::kDataLoss);
}

FusionSelector OneLayerSelector() {
  return testing::ConstantSelector({-1.0f, 2.0f, 0.5f, 0.0f}, 0.25f);
}

TEST(ModelMetadata, AFusionSelectorTravelsInTheMetadata) {
  ModelMetadata m = Metadata();
  m.network.prior = PriorKind::kFusion;
  m.fusion = OneLayerSelector();
  m.fusion->empty_cost_m2 = 0.7f;
  m.fusion->constant_velocity_steps = 3;
  m.fusion->constant_velocity_below_m = 0.3f;
  // Written only where set: a selector without it keeps its JSON as it was.
  EXPECT_EQ(FusionSelectorToJson(*m.fusion).find("newest_within_m"), std::string::npos);
  m.fusion->newest_within_m = 2.5f;
  absl::StatusOr<ModelMetadata> back = ModelMetadataFromJson(ModelMetadataToJson(m), "m");
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_TRUE(back->fusion.has_value());
  EXPECT_EQ(back->network.prior, PriorKind::kFusion);
  EXPECT_EQ(back->fusion->layers[0].bias, m.fusion->layers[0].bias);
  EXPECT_EQ(back->fusion->layers[0].weight, m.fusion->layers[0].weight);
  EXPECT_FLOAT_EQ(back->fusion->empty_cost_m2, 0.7f);
  EXPECT_EQ(back->fusion->constant_velocity_steps, 3);
  EXPECT_FLOAT_EQ(back->fusion->constant_velocity_below_m, 0.3f);
  EXPECT_FLOAT_EQ(back->fusion->newest_within_m, 2.5f);
  m.fusion->newest_within_m = -1.0f;
  EXPECT_FALSE(m.fusion->Validate().ok());
  m.fusion->newest_within_m = kMaxNewestWithinM * 2;
  EXPECT_FALSE(m.fusion->Validate().ok());
  EXPECT_EQ(back->fusion->ParameterCount(), kFusionFeatures * kFusionChoices + kFusionChoices);
  EXPECT_TRUE(CheckConsistent(*back).ok());
}

TEST(ModelMetadata, AFusionPriorNeedsItsSelectorAndOnlyItHasOne) {
  ModelMetadata m = Metadata();
  m.network.prior = PriorKind::kFusion;
  EXPECT_EQ(CheckConsistent(m).code(), absl::StatusCode::kInvalidArgument);
  m.network.prior = PriorKind::kRayTracing;
  m.fusion = OneLayerSelector();
  EXPECT_EQ(CheckConsistent(m).code(), absl::StatusCode::kInvalidArgument);
}

TEST(ModelMetadata, MalformedSelectorsAreRefusedWithTheReason) {
  const nlohmann::json good = nlohmann::json::parse(FusionSelectorToJson(OneLayerSelector()));
  ASSERT_TRUE(FusionSelectorFromJson(good.dump()).ok());
  // A selector written before constant_velocity_steps existed chooses everywhere.
  nlohmann::json old = good;
  old.erase("constant_velocity_steps");
  EXPECT_EQ(FusionSelectorFromJson(old.dump())->constant_velocity_steps, 0);
  old.erase("constant_velocity_below_m");
  EXPECT_EQ(FusionSelectorFromJson(old.dump())->constant_velocity_below_m, 0.0f);
  std::vector<nlohmann::json> bad(14, good);
  bad[0]["features"] = 19;
  bad[1]["mean"] = {1, 2};
  bad[2]["std"][3] = 0;
  bad[3]["layers"][0]["inputs"] = 7;
  bad[4]["layers"][0]["outputs"] = 3;
  bad[5]["layers"][0]["bias"] = "x";
  bad[6]["layers"] = nlohmann::json::array();
  bad[7]["layers"][0]["weight"][0] = nullptr;
  bad[8]["constant_velocity_steps"] = -1;
  bad[9]["constant_velocity_steps"] = 65;
  bad[10]["constant_velocity_steps"] = "two";
  bad[11]["constant_velocity_below_m"] = -0.1;
  bad[12]["constant_velocity_below_m"] = 10.5;
  bad[13]["constant_velocity_below_m"] = "slow";
  for (size_t i = 0; i < bad.size(); ++i) {
    absl::StatusOr<FusionSelector> s = FusionSelectorFromJson(bad[i].dump());
    EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument) << i;
    EXPECT_NE(s.status().message().find("fusion selector"), std::string::npos) << i;
  }
  EXPECT_FALSE(FusionSelectorFromJson("[1, 2]").ok());
  EXPECT_FALSE(FusionSelectorFromJson("{").ok());
  // Inside model metadata the error names the file.
  ModelMetadata m = Metadata();
  m.network.prior = PriorKind::kFusion;
  nlohmann::json j = nlohmann::json::parse(ModelMetadataToJson(m));
  j["fusion"] = bad[3];
  absl::StatusOr<ModelMetadata> back = ModelMetadataFromJson(j.dump(), "f.lcm");
  EXPECT_EQ(back.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(back.status().message().find("f.lcm: "), std::string::npos);
}

}  // namespace
}  // namespace lidarcast
