// The simulator's throughput for the HDL-64E in the default town. Target (issue 3): at least 10
// scans per second on the 2-core development machine, traffic and file writing included.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "lidarcast/sim/lidar_simulator.h"
#include "lidarcast/sim/sequence_simulation.h"
#include "lidarcast/sim/town.h"
#include "lidarcast/sim/traffic.h"

namespace lidarcast::sim {
namespace {

void BM_GenerateTown(benchmark::State& state) {
  const TownConfig config = *TownPreset("town");
  uint64_t seed = 0;
  for (auto _ : state)
    benchmark::DoNotOptimize(GenerateTown(config, ++seed).mesh().triangle_count());
}
BENCHMARK(BM_GenerateTown)->Unit(benchmark::kMillisecond);

// One sweep: traffic step and ray casting (state.range(0) threads).
void BM_ScanHdl64(benchmark::State& state) {
  const Town town = GenerateTown(*TownPreset("town"), 1);
  Traffic traffic(town, 1);
  const LidarModel model = DefaultLidarModel(*SensorPreset("hdl64e"));
  auto lidar = *LidarSimulator::Create(town.mesh(), model, static_cast<int>(state.range(0)));
  Eigen::Isometry3d mount = Eigen::Isometry3d::Identity();
  mount.translation().z() = 1.73;
  int64_t points = 0;
  uint64_t frame = 0;
  for (auto _ : state) {
    traffic.Step(0.05f);
    traffic.Step(0.05f);
    SweepPoses poses;
    poses.sensor = poses.sweep_start = poses.sweep_end = traffic.EgoPose() * mount;
    points += static_cast<int64_t>(lidar->Scan(poses, traffic.Agents(), ++frame).size());
  }
  state.counters["points_per_scan"] = static_cast<double>(points) / state.iterations();
  state.counters["scans_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ScanHdl64)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// A whole 50-scan sequence as lidarcast-sim writes it (town, traffic, rays, .bin files, poses).
void BM_Sequence50(benchmark::State& state) {
  SimulationConfig config;
  config.town = *TownPreset("town");
  config.sensor = *SensorPreset("hdl64e");
  config.lidar = DefaultLidarModel(config.sensor);
  config.frames = 50;
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "lidarcast_sim_bench";
  for (auto _ : state) {
    config.seed++;
    benchmark::DoNotOptimize(SimulateSequence(config, dir)->frames);
  }
  std::filesystem::remove_all(dir);
  state.counters["scans_per_s"] =
      benchmark::Counter(50.0 * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Sequence50)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

}  // namespace
}  // namespace lidarcast::sim

BENCHMARK_MAIN();
