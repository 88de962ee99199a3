// The session odometry's cost per scan at the HDL-64E's full 64 x 2048 (about 115,000 points a
// scan) on a simulated town drive (the load test's): each scan registered against the voxel map of
// the ones before it, as a server session does when its client sends no poses. The first scans only
// build the map; the benchmark times the registration of the drive's later scans. state.range(0) 1:
// the drive played forwards, then backwards (as lidarcast-loadtest replays it: the turn round is a
// jump of twice the speed off the constant-velocity guess).
#include <benchmark/benchmark.h>

#include <filesystem>
#include <vector>

#include "lidarcast/base/random.h"
#include "lidarcast/geometry/scan_odometry.h"
#include "lidarcast/io/kitti_sequence.h"
#include "lidarcast/sim/sequence_simulation.h"

namespace lidarcast {
namespace {

constexpr int kFrames = 40;
constexpr int kMapFrames = 4;  // registered before the timing starts

const std::vector<PointCloud>& TownScans() {
  static const std::vector<PointCloud>* scans = [] {
    sim::SimulationConfig config;
    config.town = *sim::TownPreset("town");
    config.sensor = *SensorPreset("hdl64e");
    config.lidar = sim::DefaultLidarModel(config.sensor);
    config.frames = kFrames;
    config.seed = sim::HashSeed(77, 0);  // lidarcast-sim --seed 77's sequence 00
    const auto dir = std::filesystem::temp_directory_path() / "lidarcast_odometry_bench";
    (void)sim::SimulateSequence(config, dir);
    const KittiSequence seq = *KittiSequence::Open(dir);
    auto* out = new std::vector<PointCloud>;
    for (int f = 0; f < seq.num_frames(); ++f) out->push_back(*seq.Scan(f));
    std::filesystem::remove_all(dir);
    return out;
  }();
  return *scans;
}

void BM_SessionOdometryScan(benchmark::State& state) {
  std::vector<const PointCloud*> scans;
  for (const PointCloud& scan : TownScans()) scans.push_back(&scan);
  if (state.range(0) == 1) {
    for (int f = kFrames - 2; f >= 0; --f) scans.push_back(&TownScans()[f]);
  }
  int64_t registered = 0, iterations = 0;
  for (auto _ : state) {
    state.PauseTiming();
    ScanOdometry odometry;
    for (int f = 0; f < kMapFrames; ++f) odometry.Register(*scans[f]);
    state.ResumeTiming();
    for (size_t f = kMapFrames; f < scans.size(); ++f) {
      const OdometryStep step = odometry.Register(*scans[f]);
      iterations += step.iterations;
      ++registered;
    }
  }
  state.SetItemsProcessed(registered);
  {
    ScanOdometry odometry;
    for (const PointCloud* scan : scans) odometry.Register(*scan);
    state.counters["map_voxels"] = static_cast<double>(odometry.map().voxels());
    state.counters["map_points"] = static_cast<double>(odometry.map().points());
  }
  state.counters["s_per_scan"] = benchmark::Counter(
      static_cast<double>(registered), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["iterations_per_scan"] =
      static_cast<double>(iterations) / static_cast<double>(registered);
}
BENCHMARK(BM_SessionOdometryScan)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace lidarcast

BENCHMARK_MAIN();
