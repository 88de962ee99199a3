// Projection of a 120,000-point HDL-64E-like scan into 64 x 2048 and re-projection back, on one
// core. Target (issue 2): at most 1 ms each.
#include <benchmark/benchmark.h>

#include "lidarcast/geometry/range_projector.h"
#include "synthetic_scan.h"

namespace lidarcast {
namespace {

// state.range(0): 1 for KITTI's ring order, 0 for firing order.
PointCloud Scan120k(const SensorConfig& sensor, bool ring_order = true) {
  testing::SyntheticScanOptions o;
  o.azimuth_steps = 1970;  // 64 beams x 1970 steps x 95% returns ~ 120,000 points
  o.ring_order = ring_order;
  return testing::SyntheticScan(sensor, o);
}

void BM_ProjectRangeAndIndex(benchmark::State& state) {
  const RangeProjector p = *RangeProjector::Create(*SensorPreset("hdl64e"));
  const PointCloud cloud = Scan120k(p.config(), state.range(0) != 0);
  RangeImage image;
  ProjectionOptions options;
  options.with_attributes = false;
  for (auto _ : state) {
    p.ProjectInto(cloud, &image, options);
    benchmark::DoNotOptimize(image.range.data());
  }
  state.counters["points"] = static_cast<double>(cloud.size());
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(cloud.size()));
}
BENCHMARK(BM_ProjectRangeAndIndex)
    ->ArgName("ring_order")
    ->Arg(1)
    ->Arg(0)
    ->Unit(benchmark::kMicrosecond);

void BM_ProjectWithAttributes(benchmark::State& state) {
  const RangeProjector p = *RangeProjector::Create(*SensorPreset("hdl64e"));
  const PointCloud cloud = Scan120k(p.config(), state.range(0) != 0);
  RangeImage image;
  for (auto _ : state) {
    p.ProjectInto(cloud, &image);
    benchmark::DoNotOptimize(image.xyz.data());
  }
  state.counters["points"] = static_cast<double>(cloud.size());
}
BENCHMARK(BM_ProjectWithAttributes)
    ->ArgName("ring_order")
    ->Arg(1)
    ->Arg(0)
    ->Unit(benchmark::kMicrosecond);

void BM_Reproject(benchmark::State& state) {
  const RangeProjector p = *RangeProjector::Create(*SensorPreset("hdl64e"));
  const RangeImage image = p.Project(Scan120k(p.config()));
  for (auto _ : state) {
    PointCloud back = p.Reproject(image.range);
    benchmark::DoNotOptimize(back.points.data());
  }
  state.counters["pixels_valid"] = static_cast<double>(image.valid_count());
}
BENCHMARK(BM_Reproject)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace lidarcast

BENCHMARK_MAIN();
