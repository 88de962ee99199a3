// Chamfer distance of two 120,000-point scans: KD-trees against brute force; nearest-point
// searches on real scans, nanoflann's tree against NearestPointTree.
// Target (issue 2): at least 50x faster than brute force at this size.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "absl/strings/str_format.h"
#include "lidarcast/geometry/chamfer.h"
#include "lidarcast/geometry/nearest_point_tree.h"
#include "lidarcast/geometry/point_kd_tree.h"
#include "lidarcast/io/kitti_io.h"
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

// Two real HDL-64E scans of KITTI 00, three frames apart (../shared/data, not in the repository):
// every point of one finds its nearest point of the other, the searches of a Chamfer distance.
std::vector<Eigen::Vector3f> RealScan(int frame) {
  const std::filesystem::path path =
      std::filesystem::path(LIDARCAST_SOURCE_DIR) /
      absl::StrFormat("../shared/data/kitti_odometry_00_0-50/sequences/00/velodyne/%06d.bin",
                      frame);
  absl::StatusOr<PointCloud> cloud = ReadKittiScan(path);
  return cloud.ok() ? cloud->points : std::vector<Eigen::Vector3f>{};
}

void SetQueryCounters(benchmark::State& state, size_t queries) {
  state.counters["ns_per_query"] = benchmark::Counter(
      static_cast<double>(queries),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

// One query at a time (nanoflann: PointKdTree; NearestPointTree::Nearest), one core.
template <typename Tree>
void BM_NearestOnRealScans(benchmark::State& state) {
  const auto target = RealScan(20), queries = RealScan(23);
  if (target.empty() || queries.empty()) {
    state.SkipWithError("../shared/data/kitti_odometry_00_0-50 is not here");
    return;
  }
  const Tree tree(target);
  for (auto _ : state) {
    double sum = 0;
    for (const Eigen::Vector3f& q : queries) sum += tree.Nearest(q).squared_distance;
    benchmark::DoNotOptimize(sum);
  }
  SetQueryCounters(state, queries.size());
}
BENCHMARK_TEMPLATE(BM_NearestOnRealScans, PointKdTree)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_NearestOnRealScans, NearestPointTree)->Unit(benchmark::kMillisecond);

// Every point of the query scan's tree at once, a leaf at a time (the Chamfer distance's path),
// one core.
void BM_NearestAllOnRealScans(benchmark::State& state) {
  const auto target = RealScan(20), queries = RealScan(23);
  if (target.empty() || queries.empty()) {
    state.SkipWithError("../shared/data/kitti_odometry_00_0-50 is not here");
    return;
  }
  const NearestPointTree tree(target), query_tree(queries);
  for (auto _ : state) benchmark::DoNotOptimize(tree.NearestAll(query_tree, 1).data());
  SetQueryCounters(state, queries.size());
}
BENCHMARK(BM_NearestAllOnRealScans)->Unit(benchmark::kMillisecond);

template <typename Tree>
void BM_BuildOnRealScans(benchmark::State& state) {
  const auto target = RealScan(20);
  if (target.empty()) {
    state.SkipWithError("../shared/data/kitti_odometry_00_0-50 is not here");
    return;
  }
  for (auto _ : state) benchmark::DoNotOptimize(Tree(target).size());
}
BENCHMARK_TEMPLATE(BM_BuildOnRealScans, PointKdTree)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_BuildOnRealScans, NearestPointTree)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace lidarcast

BENCHMARK_MAIN();
