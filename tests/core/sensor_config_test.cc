#include "lidarcast/geometry/sensor_config.h"

#include <gtest/gtest.h>

#include <fstream>

#include "test_paths.h"

namespace lidarcast {
namespace {

TEST(SensorConfig, KittiPresetMatchesTheReference) {
  const SensorConfig s = *SensorPreset("hdl64e");
  EXPECT_EQ(s.height, 64);
  EXPECT_EQ(s.width, 2048);
  EXPECT_EQ(s.fov_up_deg, 3.0);
  EXPECT_EQ(s.fov_down_deg, -25.0);
  EXPECT_EQ(s.min_range_m, 1.0);
  EXPECT_EQ(s.max_range_m, 85.0);
  EXPECT_NEAR(s.fov_rad(), 28.0 * M_PI / 180.0, 1e-12);
  EXPECT_EQ(SensorPreset("apollo")->max_range_m, 110.0);
}

TEST(SensorConfig, EveryPresetIsValid) {
  ASSERT_GE(SensorPresetNames().size(), 6u);
  for (const std::string& name : SensorPresetNames()) {
    absl::StatusOr<SensorConfig> s = SensorPreset(name);
    ASSERT_TRUE(s.ok()) << name;
    EXPECT_TRUE(s->Validate().ok()) << name;
  }
  EXPECT_EQ(SensorPreset("OS1-128")->height, 128);
}

TEST(SensorConfig, UnknownPresetNamesTheKnownOnes) {
  absl::StatusOr<SensorConfig> s = SensorPreset("hdl32");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("vlp16"), std::string::npos);
}

TEST(SensorConfig, RejectsInvalidValues) {
  auto invalid = [](auto mutate) {
    SensorConfig s = *SensorPreset("hdl64e");
    mutate(s);
    return s.Validate();
  };
  EXPECT_FALSE(invalid([](SensorConfig& s) { s.height = 0; }).ok());
  EXPECT_FALSE(invalid([](SensorConfig& s) { s.width = -5; }).ok());
  EXPECT_FALSE(invalid([](SensorConfig& s) { s.width = 1 << 20; }).ok());
  EXPECT_FALSE(invalid([](SensorConfig& s) { s.fov_up_deg = -30.0; }).ok());
  EXPECT_FALSE(invalid([](SensorConfig& s) { s.fov_down_deg = -95.0; }).ok());
  EXPECT_FALSE(invalid([](SensorConfig& s) { s.fov_up_deg = std::nan(""); }).ok());
  EXPECT_FALSE(invalid([](SensorConfig& s) { s.max_range_m = 0.5; }).ok());
  EXPECT_FALSE(invalid([](SensorConfig& s) { s.min_range_m = -1.0; }).ok());
  const absl::Status s = invalid([](SensorConfig& c) { c.height = 0; });
  EXPECT_NE(s.message().find("height"), std::string::npos);
}

TEST(SensorConfig, JsonRoundTrip) {
  SensorConfig s = *SensorPreset("os1-64");
  s.width = 2048;
  absl::StatusOr<SensorConfig> back = SensorConfigFromJson(SensorConfigToJson(s));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, s);
}

TEST(SensorConfig, JsonOverridesAPreset) {
  absl::StatusOr<SensorConfig> s =
      SensorConfigFromJson(R"({"preset": "vlp16", "width": 1024, "max_range_m": 60})");
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->height, 16);
  EXPECT_EQ(s->width, 1024);
  EXPECT_EQ(s->max_range_m, 60.0);
  EXPECT_EQ(s->name, "custom");
}

TEST(SensorConfig, JsonErrorsAreClear) {
  EXPECT_EQ(SensorConfigFromJson("{").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(SensorConfigFromJson("[1]").ok());
  EXPECT_NE(SensorConfigFromJson(R"({"heigth": 64})").status().message().find("heigth"),
            std::string::npos);
  EXPECT_FALSE(SensorConfigFromJson(R"({"height": "64"})").ok());
  EXPECT_FALSE(SensorConfigFromJson(R"({"height": 64.5})").ok());
  EXPECT_FALSE(SensorConfigFromJson(R"({"height": 99999999999})").ok());
  EXPECT_FALSE(SensorConfigFromJson(R"({"width": 0})").ok());
}

class SensorConfigFileTest : public testing::TempDirTest {};

TEST_F(SensorConfigFileTest, LoadsPresetsAndFiles) {
  EXPECT_EQ(LoadSensorConfig("vlp32c")->height, 32);
  const std::filesystem::path path = dir() / "sensor.json";
  std::ofstream(path) << R"({"name": "mine", "height": 32, "width": 1024})";
  absl::StatusOr<SensorConfig> s = LoadSensorConfig(path.string());
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->name, "mine");
  EXPECT_FALSE(LoadSensorConfig((dir() / "missing.json").string()).ok());
  std::ofstream(path) << R"({"height": -3})";
  absl::StatusOr<SensorConfig> bad = LoadSensorConfig(path.string());
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("sensor.json"), std::string::npos);
}

}  // namespace
}  // namespace lidarcast
