// Chamfer distance of two 120,000-point scans: KD-tree (nanoflann) against brute force.
// Target (issue 2): at least 50x faster than brute force at this size.
#include <benchmark/benchmark.h>

#include "lidarcast/geometry/chamfer.h"
#include "synthetic_scan.h"

namespace lidarcast {
namespace {

std::vector<Eigen::Vector3f> Scan(uint64_t seed) {
  testing::SyntheticScanOptions o;
  o.azimuth_steps = 1970;
  o.seed = seed;
  return testing::SyntheticScan(*SensorPreset("hdl64e"), o).points;
}

void BM_ChamferKdTree(benchmark::State& state) {
  const auto a = Scan(1);
  const auto b = Scan(2);
  ChamferOptions options;
  options.threads = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(ChamferDistance(a, b, options)->distance);
  state.counters["points"] = static_cast<double>(a.size());
}
BENCHMARK(BM_ChamferKdTree)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ChamferBruteForce(benchmark::State& state) {
  const auto a = Scan(1);
  const auto b = Scan(2);
  ChamferOptions options;
  options.threads = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(BruteForceChamferDistance(a, b, options)->distance);
  state.counters["points"] = static_cast<double>(a.size());
}
BENCHMARK(BM_ChamferBruteForce)
    ->Arg(2)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_ChamferSampled32k(benchmark::State& state) {
  const auto a = Scan(1);
  const auto b = Scan(2);
  for (auto _ : state) benchmark::DoNotOptimize(SampledChamferDistance(a, b, 32768, 1)->distance);
}
BENCHMARK(BM_ChamferSampled32k)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace lidarcast

BENCHMARK_MAIN();
