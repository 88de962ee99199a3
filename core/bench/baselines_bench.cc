// The baselines' cost per window on a simulated town drive at 64 x 512 (the old default model's
// resolution, about 30,000 points per scan): constant velocity and ray tracing with the motion
// from poses and from ICP. Then a fusion model's prior at the HDL-64E's full 64 x 2048 (about
// 115,000 points per scan): rendering the candidates (every past scan moved and projected per
// step: constant velocity and ray tracing at once), the features and the selector of one frame,
// and the whole choice with a selector of the shipped model's shape (20-32-32-4; its weights do
// not change the cost); ray tracing alone at 64 x 2048 for comparison.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <filesystem>
#include <map>
#include <string>
#include <thread>

#include "lidarcast/base/allocator_tuning.h"
#include "lidarcast/base/random.h"
#include "lidarcast/io/kitti_sequence.h"
#include "lidarcast/predict/baselines.h"
#include "lidarcast/predict/engine_predictor.h"
#include "lidarcast/predict/fused_predictor.h"
#include "lidarcast/predict/fusion_candidates.h"
#include "lidarcast/sim/sequence_simulation.h"

namespace lidarcast {
namespace {

struct Drive {
  RangeProjector projector;
  PredictorInput with_poses;
  PredictorInput without_poses;
};

// The first 5 scans of a simulated town drive at `width` columns, made once per width.
const Drive& TownDrive(int width = 512) {
  static std::map<int, const Drive*>* drives = new std::map<int, const Drive*>;
  const Drive*& drive = (*drives)[width];
  if (drive != nullptr) return *drive;
  drive = [width] {
    // As the engine does: Debian's LibTorch counts one core on this project's CPUs.
    torch::set_num_threads(static_cast<int>(std::thread::hardware_concurrency()));
    sim::SimulationConfig config;
    config.town = *sim::TownPreset("town");
    config.sensor = *SensorPreset("hdl64e");
    config.sensor.width = width;
    config.lidar = sim::DefaultLidarModel(config.sensor);
    config.frames = 5;
    config.seed = 5;
    const auto dir = std::filesystem::temp_directory_path() /
                     ("lidarcast_baselines_bench_" + std::to_string(width));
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

FusionSelector RandomSelector() {
  sim::Rng rng(7);
  FusionSelector s;
  s.mean.assign(kFusionFeatures, 0.0f);
  s.std.assign(kFusionFeatures, 1.0f);
  int inputs = kFusionFeatures;
  for (int outputs : {32, 32, kFusionChoices}) {
    DenseLayer l;
    l.inputs = inputs;
    l.outputs = outputs;
    for (int i = 0; i < inputs * outputs; ++i) l.weight.push_back(rng.Uniform(-0.3, 0.3));
    l.bias.assign(outputs, 0.0f);
    s.layers.push_back(std::move(l));
    inputs = outputs;
  }
  return s;
}

// state.range(0): 1 with poses, 0 by ICP.
void BM_FusionCandidates(benchmark::State& state) {
  const Drive& d = TownDrive(2048);
  const PredictorInput& in = state.range(0) ? d.with_poses : d.without_poses;
  for (auto _ : state) {
    benchmark::DoNotOptimize(RenderFusionCandidates(in, d.projector, 5)->steps.size());
  }
  state.SetLabel(state.range(0) ? "poses" : "ICP");
}
BENCHMARK(BM_FusionCandidates)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

void BM_FusedPredictor(benchmark::State& state) {
  const Drive& d = TownDrive(2048);
  const FusedPredictor predictor(RandomSelector(), d.projector, 5);
  const PredictorInput& in = state.range(0) ? d.with_poses : d.without_poses;
  for (auto _ : state) benchmark::DoNotOptimize(predictor.Predict(in)->ranges.size());
  state.SetLabel(state.range(0) ? "poses" : "ICP");
}
BENCHMARK(BM_FusedPredictor)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

// One predicted frame: the features of every pixel, then the selector on them.
void BM_FusionFeatures(benchmark::State& state) {
  const Drive& d = TownDrive(2048);
  const WindowCandidates c = *RenderFusionCandidates(d.with_poses, d.projector, 5);
  std::vector<float> features;
  for (auto _ : state) {
    FusionFeatures(c, 2, d.projector, &features);
    benchmark::DoNotOptimize(features.data());
  }
}
BENCHMARK(BM_FusionFeatures)->Unit(benchmark::kMillisecond);

void BM_SelectFusionChoices(benchmark::State& state) {
  const Drive& d = TownDrive(2048);
  const WindowCandidates c = *RenderFusionCandidates(d.with_poses, d.projector, 5);
  std::vector<float> features;
  FusionFeatures(c, 2, d.projector, &features);
  const FusionSelector selector = RandomSelector();
  for (auto _ : state) benchmark::DoNotOptimize(SelectFusionChoices(selector, features).data());
}
BENCHMARK(BM_SelectFusionChoices)->Unit(benchmark::kMillisecond);

void BM_RayTracing2048(benchmark::State& state) {
  const Drive& d = TownDrive(2048);
  const BaselinePredictor predictor(BaselineKind::kRayTracing, d.projector, 5);
  const PredictorInput& in = state.range(0) ? d.with_poses : d.without_poses;
  for (auto _ : state) benchmark::DoNotOptimize(predictor.Predict(in)->ranges.size());
  state.SetLabel(state.range(0) ? "poses" : "ICP");
}
BENCHMARK(BM_RayTracing2048)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

// The shipped default as the server runs it: EnginePredictor::PredictBatch on state.range(0)
// windows at once (the fusion prior of each in parallel, then the engine, whose network is
// skipped); compare with BM_FusedPredictor/1, the prior of one window alone.
const Engine& ShippedFusionEngine() {
  static const Engine* engine = [] {
    auto loaded = Engine::Load(std::filesystem::path(LIDARCAST_SOURCE_DIR) /
                               "models/fusion-hdl64e-64x2048.lcm");
    if (!loaded.ok()) std::abort();
    return loaded->release();
  }();
  return *engine;
}

void BM_ServedFusionBatch(benchmark::State& state) {
  const Drive& d = TownDrive(2048);
  const EnginePredictor predictor(&ShippedFusionEngine());
  const std::vector<const PredictorInput*> batch(state.range(0), &d.with_poses);
  for (auto _ : state) benchmark::DoNotOptimize(predictor.PredictBatch(batch)->size());
  state.SetLabel("poses, per batch");
}
BENCHMARK(BM_ServedFusionBatch)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace lidarcast

int main(int argc, char** argv) {
  lidarcast::TuneAllocatorForWindows();  // as the server does
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
