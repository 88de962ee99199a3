#include "lidarcast/model/model_metadata.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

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

}  // namespace
}  // namespace lidarcast
