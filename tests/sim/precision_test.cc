// bf16 is the server's default precision on CPUs with AVX-512 BF16 (--precision auto): on held-out
// simulated data the shipped, trained model's Chamfer distance must move by at most 1% for it.
#include <gtest/gtest.h>

#include <cmath>

#include "lidarcast/network/model_file.h"
#include "lidarcast/predict/engine.h"
#include "lidarcast/sim/sequence_simulation.h"
#include "lidarcast/train/precision_comparison.h"
#include "test_paths.h"

namespace lidarcast {
namespace {

class PrecisionTest : public testing::TempDirTest {};

TEST(ResolvePrecision, AutoIsBf16OnlyOnACpuWithAvx512Bf16) {
  EXPECT_EQ(ResolvePrecision("auto", "cpu"), CpuHasAvx512Bf16() ? "bf16" : "fp32");
  EXPECT_EQ(ResolvePrecision("auto", "cuda:0"), "fp32");
  EXPECT_EQ(ResolvePrecision("fp32", "cpu"), "fp32");
  EXPECT_EQ(ResolvePrecision("bf16", "cuda"), "bf16");
}

TEST_F(PrecisionTest, ShippedModelInBf16IsWithinOnePercentOfFp32OnHeldOutDrives) {
  if (!CpuHasAvx512Bf16()) {
    GTEST_SKIP() << "no AVX-512 BF16 on this CPU: --precision auto stays fp32 here";
  }
  const std::filesystem::path model =
      std::filesystem::path(LIDARCAST_SOURCE_DIR) / "models" / "tcnet-town-64x512.lcm";
  absl::StatusOr<ModelMetadata> meta = ReadModelMetadata(model);
  ASSERT_TRUE(meta.ok()) << meta.status();
  // A town the model never trained on (it trained on seed 1; models/README.md).
  sim::SimulationConfig c;
  c.town = *sim::TownPreset("town");
  c.sensor = meta->sensor;
  c.lidar = sim::DefaultLidarModel(*SensorPreset("hdl64e"));
  c.frames = 18;
  c.seed = 2;
  ASSERT_TRUE(sim::SimulateSequence(c, dir() / "sequences" / "00").ok());
  absl::StatusOr<WindowDataset> data =
      WindowDataset::Load(dir(), {"00"}, meta->sensor, meta->network.past_frames,
                          meta->network.future_frames(), {}, meta->network.prior);
  ASSERT_TRUE(data.ok()) << data.status();
  absl::StatusOr<PrecisionComparison> cmp =
      ComparePrecisions(model, *data, {"fp32", "auto"}, data->size());
  ASSERT_TRUE(cmp.ok()) << cmp.status();
  ASSERT_EQ(cmp->precisions, (std::vector<std::string>{"fp32", "bf16"}));
  double fp32_mean = 0, bf16_mean = 0;
  for (size_t f = 0; f < cmp->windows_per_step.size(); ++f) {
    ASSERT_GE(cmp->windows_per_step[f], 8) << "step " << f + 1;
    const double fp32 = cmp->chamfer[0][f], bf16 = cmp->chamfer[1][f];
    EXPECT_LE(std::abs(bf16 - fp32), 0.01 * fp32)
        << "step " << f + 1 << ": " << fp32 << " " << bf16;
    fp32_mean += fp32;
    bf16_mean += bf16;
  }
  EXPECT_LE(std::abs(bf16_mean - fp32_mean), 0.01 * fp32_mean);
}

}  // namespace
}  // namespace lidarcast
