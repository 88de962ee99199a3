// The baselines' cost per window on a simulated town drive at 64 x 512 (the shipped model's
// resolution, about 30,000 points per scan): constant velocity and ray tracing with the motion
// from poses and from ICP. Ray tracing is also the shipped model's prior, computed per window.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "lidarcast/io/kitti_sequence.h"
#include "lidarcast/predict/baselines.h"
#include "lidarcast/sim/sequence_simulation.h"

namespace lidarcast {
namespace {

struct Drive {
  RangeProjector projector;
  PredictorInput with_poses;
  PredictorInput without_poses;
};

const Drive& TownDrive() {
  static const Drive* drive = [] {
    sim::SimulationConfig config;
    config.town = *sim::TownPreset("town");
    config.sensor = *SensorPreset("hdl64e");
    config.sensor.width = 512;
    config.lidar = sim::DefaultLidarModel(config.sensor);
    config.frames = 5;
    config.seed = 5;
    const auto dir = std::filesystem::temp_directory_path() / "lidarcast_baselines_bench";
    (void)sim::SimulateSequence(config, dir);
    const KittiSequence seq = *KittiSequence::Open(dir);
    auto* d = new Drive{*RangeProjector::Create(config.sensor), {}, {}};
    const std::vector<Pose> poses = seq.lidar_poses();
    for (int f = 0; f < 5; ++f) {
      d->with_poses.past_ranges.push_back(d->projector.Project(*seq.Scan(f), {false}).range);
      d->with_poses.past_poses.push_back(poses[f]);
    }
    d->without_poses.past_ranges = d->with_poses.past_ranges;
    std::filesystem::remove_all(dir);
    return d;
  }();
  return *drive;
}

// state.range(0): the baseline; state.range(1): 1 with poses, 0 by ICP.
void BM_Baseline(benchmark::State& state) {
  const Drive& d = TownDrive();
  const auto kind = static_cast<BaselineKind>(state.range(0));
  const BaselinePredictor predictor(kind, d.projector, 5);
  const PredictorInput& in = state.range(1) ? d.with_poses : d.without_poses;
  for (auto _ : state) benchmark::DoNotOptimize(predictor.Predict(in)->ranges.size());
  state.SetLabel(std::string(BaselineName(kind)) + (state.range(1) ? ", poses" : ", ICP"));
}
BENCHMARK(BM_Baseline)
    ->Args({static_cast<int>(BaselineKind::kConstantVelocity), 1})
    ->Args({static_cast<int>(BaselineKind::kConstantVelocity), 0})
    ->Args({static_cast<int>(BaselineKind::kRayTracing), 1})
    ->Args({static_cast<int>(BaselineKind::kRayTracing), 0})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace lidarcast

BENCHMARK_MAIN();
