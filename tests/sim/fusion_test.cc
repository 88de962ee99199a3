#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "lidarcast/geometry/chamfer.h"
#include "lidarcast/io/kitti_sequence.h"
#include "lidarcast/network/model_file.h"
#include "lidarcast/predict/baselines.h"
#include "lidarcast/predict/engine.h"
#include "lidarcast/predict/engine_predictor.h"
#include "lidarcast/predict/fused_predictor.h"
#include "lidarcast/predict/fusion_candidates.h"
#include "lidarcast/sim/sequence_simulation.h"
#include "lidarcast/train/fusion_training.h"
#include "model_test_util.h"
#include "test_paths.h"

namespace lidarcast {
namespace {

// A simulated town drive with traffic at 16 x 256, P + F = 10 frames and two more, so that there
// are three windows.
class FusionTest : public testing::TempDirTest {
 protected:
  void SetUp() override {
    TempDirTest::SetUp();
    sim::SimulationConfig c;
    c.town = *sim::TownPreset("town");
    c.sensor = *SensorPreset("hdl64e");
    c.sensor.width = 512;
    c.lidar = sim::DefaultLidarModel(c.sensor);
    c.frames = 12;
    c.seed = 5;
    c.warmup_s = 4.0;
    ASSERT_TRUE(sim::SimulateSequence(c, dir() / "sequences" / "00").ok());
    sensor_ = c.sensor;
    projector_ = std::make_unique<RangeProjector>(*RangeProjector::Create(sensor_));
    absl::StatusOr<FusionDrive> d =
        LoadFusionDrive("sim", *OpenRecordedDrive(dir() / "sequences" / "00"), *projector_);
    ASSERT_TRUE(d.ok()) << d.status();
    drive_ = *std::move(d);
    ASSERT_EQ(drive_.ranges.size(), 12u);
    ASSERT_EQ(drive_.poses.size(), 12u);
  }
  PredictorInput Window(bool with_poses, int t = 0) const {
    PredictorInput in;
    in.past_ranges.assign(drive_.ranges.begin() + t, drive_.ranges.begin() + t + 5);
    if (with_poses) in.past_poses.assign(drive_.poses.begin() + t, drive_.poses.begin() + t + 5);
    return in;
  }
  // Chooses ray tracing where it has a point, else nothing.
  static FusionSelector RayTracingSelector() {
    return testing::ConstantSelector({-5.0f, 10.0f, -5.0f, 0.0f});
  }
  SensorConfig sensor_;
  std::unique_ptr<RangeProjector> projector_;
  FusionDrive drive_;
};

TEST_F(FusionTest, CandidatesAreTheBaselinesPredictions) {
  for (bool poses : {true, false}) {
    const PredictorInput in = Window(poses);
    absl::StatusOr<WindowCandidates> c = RenderFusionCandidates(in, *projector_, 5);
    ASSERT_TRUE(c.ok()) << c.status();
    const PredictorOutput cv =
        *BaselinePredictor(BaselineKind::kConstantVelocity, *projector_, 5).Predict(in);
    const PredictorOutput rt =
        *BaselinePredictor(BaselineKind::kRayTracing, *projector_, 5).Predict(in);
    ASSERT_EQ(c->steps.size(), 5u);
    for (int k = 0; k < 5; ++k) {
      EXPECT_EQ(c->steps[k].constant_velocity, cv.ranges[k]) << "poses " << poses << " step " << k;
      EXPECT_EQ(c->steps[k].ray_tracing, rt.ranges[k]) << "poses " << poses << " step " << k;
      for (size_t i = 0; i < rt.ranges[k].size(); ++i) {
        const bool has = rt.ranges[k][i] > 0;
        ASSERT_EQ(c->steps[k].ray_tracing_source[i] >= 0, has);
        ASSERT_EQ(c->steps[k].covering[i] > 0, has);
        ASSERT_LE(c->steps[k].agreeing[i], c->steps[k].covering[i]);
        if (has) {
          ASSERT_GE(c->steps[k].agreeing[i], 1);
        }
        // The newest frame won where its point is the ray-tracing point.
        if (has && c->steps[k].ray_tracing_source[i] == 4) {
          ASSERT_EQ(cv.ranges[k][i], rt.ranges[k][i]);
        }
      }
    }
  }
}

TEST_F(FusionTest, BadWindowsAreRefused) {
  PredictorInput in = Window(true);
  in.past_ranges[2].pop_back();
  EXPECT_EQ(RenderFusionCandidates(in, *projector_, 5).status().code(),
            absl::StatusCode::kInvalidArgument);
  in = Window(true);
  in.past_poses.pop_back();
  EXPECT_EQ(RenderFusionCandidates(in, *projector_, 5).status().code(),
            absl::StatusCode::kInvalidArgument);
  in.past_ranges.resize(1);
  in.past_poses.clear();
  EXPECT_EQ(RenderFusionCandidates(in, *projector_, 5).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST_F(FusionTest, ASelectorChoosesOnlyWhatAPixelHas) {
  const PredictorInput in = Window(true);
  const WindowCandidates c = *RenderFusionCandidates(in, *projector_, 5);
  std::vector<float> features;
  FusionFeatures(c, 2, *projector_, &features);
  ASSERT_EQ(features.size(), drive_.ranges[0].size() * kFusionFeatures);
  // Prefers the newest scan, then constant velocity, then ray tracing.
  const FusionSelector s = testing::ConstantSelector({5.0f, 1.0f, 10.0f, -20.0f});
  const std::vector<uint8_t> choices = SelectFusionChoices(s, features);
  const std::vector<float> out = ApplyFusionChoices(c, 2, choices);
  const StepCandidates& step = c.steps[2];
  for (size_t i = 0; i < choices.size(); ++i) {
    const float want = (*c.newest)[i] > 0              ? (*c.newest)[i]
                       : step.constant_velocity[i] > 0 ? step.constant_velocity[i]
                                                       : step.ray_tracing[i];
    ASSERT_EQ(out[i], want) << i;
  }
}

// A selector that keeps constant velocity's points in the first steps: there every pixel with
// one takes it, the rest (and later steps) the selector's choice; the predictor and the per-image
// functions agree.
TEST_F(FusionTest, TheFirstStepsKeepConstantVelocitysPoints) {
  const PredictorInput in = Window(true);
  const WindowCandidates c = *RenderFusionCandidates(in, *projector_, 5);
  FusionSelector s = testing::ConstantSelector({5.0f, 1.0f, 10.0f, -20.0f});  // newest first
  s.constant_velocity_steps = 2;
  const PredictorOutput predicted = FusedPredictor(s, *projector_, 5).Choose(c);
  for (int step = 0; step < 5; ++step) {
    std::vector<float> features;
    FusionFeatures(c, step, *projector_, &features);
    const std::vector<uint8_t> choices = SelectFusionChoices(s, features);
    const std::vector<float> applied = ApplyFusionChoices(c, step, choices, 2);
    ASSERT_EQ(predicted.ranges[step], applied) << step;
    const StepCandidates& k = c.steps[step];
    int kept = 0, chosen = 0;
    for (size_t i = 0; i < choices.size(); ++i) {
      const float cv = k.constant_velocity[i];
      const float selected = (*c.newest)[i] > 0 ? (*c.newest)[i] : cv > 0 ? cv : k.ray_tracing[i];
      const float want = step < 2 && cv > 0 ? cv : selected;
      ASSERT_EQ(applied[i], want) << step << " " << i;
      ASSERT_EQ(predicted.mask_prob[step][i], want > 0 ? 1.0f : 0.0f);
      kept += step < 2 && cv > 0 && cv != selected;
      chosen += step >= 2 && cv > 0 && selected != cv;
    }
    // The rule changes pixels in the first steps, and the selector's choice differs later.
    if (step < 2) {
      EXPECT_GT(kept, 100) << step;
    } else {
      EXPECT_GT(chosen, 100) << step;
    }
  }
}

// Below the selector's constant_velocity_below_m the window is answered with constant velocity's
// points alone, every step, nothing filled; at or above it the selector chooses as before.
TEST_F(FusionTest, ASlowWindowIsAnsweredWithConstantVelocityAlone) {
  const PredictorInput in = Window(true);
  const WindowCandidates c = *RenderFusionCandidates(in, *projector_, 5);
  const float moved = static_cast<float>(c.motion.translation().norm());
  ASSERT_GT(moved, 0.05f);
  FusionSelector s = testing::ConstantSelector({5.0f, 1.0f, 10.0f, -20.0f});  // newest first
  s.constant_velocity_steps = 2;
  const PredictorOutput chosen = FusedPredictor(s, *projector_, 5).Choose(c);
  s.constant_velocity_below_m = moved * 1.01f;
  ASSERT_TRUE(AnswersConstantVelocity(s, c));
  const PredictorOutput slow = FusedPredictor(s, *projector_, 5).Choose(c);
  for (int step = 0; step < 5; ++step) {
    ASSERT_EQ(slow.ranges[step], c.steps[step].constant_velocity) << step;
    ASSERT_EQ(FusedRanges(s, c, step, {}), c.steps[step].constant_velocity) << step;
    for (size_t i = 0; i < slow.ranges[step].size(); ++i)
      ASSERT_EQ(slow.mask_prob[step][i], slow.ranges[step][i] > 0 ? 1.0f : 0.0f);
    // The selector would have filled pixels constant velocity leaves empty.
    EXPECT_NE(chosen.ranges[step], slow.ranges[step]) << step;
  }
  s.constant_velocity_below_m = moved * 0.99f;
  ASSERT_FALSE(AnswersConstantVelocity(s, c));
  const PredictorOutput fast = FusedPredictor(s, *projector_, 5).Choose(c);
  for (int step = 0; step < 5; ++step) {
    ASSERT_EQ(fast.ranges[step], chosen.ranges[step]) << step;
    std::vector<float> features;
    FusionFeatures(c, step, *projector_, &features);
    ASSERT_EQ(FusedRanges(s, c, step, SelectFusionChoices(s, features)), chosen.ranges[step]);
  }
}

// The newest scan's points stay candidates only where the window's motion moves them by at most
// newest_within_m by the predicted frame: a sensor moving straight moves every static point by
// its own travel, so at 1 m a frame the steps keep all of them up to the gate and none past it;
// a selector that prefers the newest point takes it only where it is kept.
TEST_F(FusionTest, TheNewestPointsAreCandidatesOnlyWhereTheMotionMovesThemLittle) {
  PredictorInput in = Window(true);
  for (int f = 0; f < 5; ++f) {
    in.past_poses[f] = Pose::Identity();
    in.past_poses[f].translation().x() = 1.0 * f;
  }
  WindowCandidates c = *RenderFusionCandidates(in, *projector_, 5);
  ASSERT_NEAR(c.motion.translation().norm(), 1.0, 1e-6);
  FusionSelector s = testing::ConstantSelector({5.0f, 1.0f, 10.0f, -20.0f});  // newest first
  const PredictorOutput all = FusedPredictor(s, *projector_, 5).Choose(c);
  s.newest_within_m = 2.5f;
  const PredictorOutput gated = FusedPredictor(s, *projector_, 5).Choose(c);
  WindowCandidates kept = c;
  KeepNewestWithin(2.5f, *projector_, &kept);
  int64_t newest_points = 0;
  for (float r : *c.newest) newest_points += r > 0;
  ASSERT_GT(newest_points, 1000);
  for (int step = 0; step < 5; ++step) {
    int64_t candidates = 0;
    for (float r : kept.steps[step].newest_kept) candidates += r > 0;
    // Steps 1 and 2 move every point by 1 and 2 m, steps 3 to 5 by 3 to 5 m.
    EXPECT_EQ(candidates, step < 2 ? newest_points : 0) << step;
    std::vector<float> features;
    FusionFeatures(kept, step, *projector_, &features);
    const std::vector<uint8_t> choices = SelectFusionChoices(s, features);
    EXPECT_EQ(gated.ranges[step], ApplyFusionChoices(kept, step, choices)) << step;
    if (step < 2) {
      EXPECT_EQ(gated.ranges[step], all.ranges[step]) << step;
    } else {
      EXPECT_NE(gated.ranges[step], all.ranges[step]) << step;
      for (size_t i = 0; i < choices.size(); ++i) ASSERT_NE(choices[i], kChooseNewest) << i;
    }
  }
  // Off (0) leaves the candidates as rendered.
  WindowCandidates untouched = c;
  KeepNewestWithin(0.0f, *projector_, &untouched);
  EXPECT_TRUE(untouched.steps[4].newest_kept.empty());
}

// The examples leave the newest point out where the served selector would not see it.
TEST_F(FusionTest, ExamplesLeaveOutTheNewestPointsPastTheGate) {
  FusionExampleOptions eo;
  eo.max_windows = 1;
  eo.pixels_per_step = 4000;
  eo.with_icp = false;
  const FusionExamples open = *CollectFusionExamples(drive_, *projector_, eo);
  eo.newest_within_m = 0.01f;
  const FusionExamples gated = *CollectFusionExamples(drive_, *projector_, eo);
  auto newest_costs = [](const FusionExamples& e) {
    int64_t n = 0;
    for (int64_t r = 0; r < e.rows; ++r) n += e.costs[r * kFusionChoices + kChooseNewest] >= 0;
    return n;
  };
  EXPECT_GT(newest_costs(open), 1000);
  EXPECT_LT(newest_costs(gated), newest_costs(open) / 10);
}

// A selector with hidden layers of odd widths (the vector code's tails) chooses what a plain
// forward pass in double chooses wherever the two best logits are apart, and the predictor, which
// computes features and choices block by block, answers what the per-image functions give.
TEST_F(FusionTest, AHiddenLayerSelectorChoosesAsAPlainForwardPass) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> uniform(-0.5f, 0.5f);
  FusionSelector s;
  for (int k = 0; k < kFusionFeatures; ++k) {
    s.mean.push_back(uniform(rng));
    s.std.push_back(1.0f + uniform(rng));
  }
  int inputs = kFusionFeatures;
  for (int outputs : {27, 7, kFusionChoices}) {
    DenseLayer l;
    l.inputs = inputs;
    l.outputs = outputs;
    for (int i = 0; i < inputs * outputs; ++i) l.weight.push_back(uniform(rng));
    for (int o = 0; o < outputs; ++o) l.bias.push_back(uniform(rng));
    s.layers.push_back(std::move(l));
    inputs = outputs;
  }
  const PredictorInput in = Window(true);
  const WindowCandidates c = *RenderFusionCandidates(in, *projector_, 5);
  const PredictorOutput predicted = FusedPredictor(s, *projector_, 5).Choose(c);
  int compared = 0;
  for (int step = 0; step < 5; ++step) {
    std::vector<float> features;
    FusionFeatures(c, step, *projector_, &features);
    const std::vector<uint8_t> choices = SelectFusionChoices(s, features);
    ASSERT_EQ(predicted.ranges[step], ApplyFusionChoices(c, step, choices)) << step;
    for (size_t i = 0; i < choices.size(); ++i) {
      const float* f = features.data() + i * kFusionFeatures;
      if (!(f[0] > 0 || f[1] > 0 || f[2] > 0)) continue;
      std::vector<double> x(f, f + kFusionFeatures);
      for (int k = 0; k < kFusionFeatures; ++k) x[k] = (x[k] - s.mean[k]) / s.std[k];
      for (size_t l = 0; l < s.layers.size(); ++l) {
        const DenseLayer& layer = s.layers[l];
        std::vector<double> y(layer.bias.begin(), layer.bias.end());
        for (int o = 0; o < layer.outputs; ++o) {
          for (int k = 0; k < layer.inputs; ++k) y[o] += layer.weight[o * layer.inputs + k] * x[k];
          if (l + 1 < s.layers.size()) y[o] = std::max(y[o], 0.0);
        }
        x = std::move(y);
      }
      std::vector<std::pair<double, int>> logits = {{x[kChooseNothing], kChooseNothing}};
      for (int k = 0; k < kChooseNothing; ++k) {
        if (f[k] > 0) logits.emplace_back(x[k], k);
      }
      std::sort(logits.rbegin(), logits.rend());
      if (logits.size() > 1 && logits[0].first - logits[1].first < 1e-3) continue;
      ASSERT_EQ(choices[i], logits[0].second) << step << " " << i;
      ++compared;
    }
  }
  EXPECT_GT(compared, 5 * 16 * 256 / 2);
}

TEST_F(FusionTest, AFusionModelServedByTheEngineIsItsSelectorsChoice) {
  ModelMetadata m;
  m.sensor = sensor_;
  m.network.past_frames = 5;
  m.network.height = sensor_.height;
  m.network.width = sensor_.width;
  m.network.channels = {4, 8};
  m.network.skip_channels = {};
  m.network.temporal_kernels = {1};
  m.network.column_fold = 8;
  m.network.max_range_m = 200;
  m.network.prior = PriorKind::kFusion;
  m.fusion = RayTracingSelector();
  TCNet net(m.network);
  {
    torch::NoGradGuard no_grad;
    net->output_layer->conv->weight.zero_();
    net->output_layer->conv->bias.zero_();
  }
  const auto path = dir() / "fusion.lcm";
  ASSERT_TRUE(SaveModel(path, m, net).ok());
  absl::StatusOr<std::unique_ptr<Engine>> engine = Engine::Load(path);
  ASSERT_TRUE(engine.ok()) << engine.status();
  EXPECT_TRUE((*engine)->network_skipped());  // its output layer is zero
  EngineOptions run_network;
  run_network.skip_constant_network = false;
  absl::StatusOr<std::unique_ptr<Engine>> engine_run = Engine::Load(path, run_network);
  ASSERT_TRUE(engine_run.ok()) << engine_run.status();
  EXPECT_FALSE((*engine_run)->network_skipped());
  const EnginePredictor served(engine->get());
  const EnginePredictor served_run(engine_run->get());
  for (bool poses : {true, false}) {
    const PredictorInput in = Window(poses, 1);
    absl::StatusOr<PredictorOutput> got = served.Predict(in);
    ASSERT_TRUE(got.ok()) << got.status();
    absl::StatusOr<PredictorOutput> got_run = served_run.Predict(in);
    ASSERT_TRUE(got_run.ok()) << got_run.status();
    EXPECT_EQ(got->ranges, got_run->ranges);  // skipping the network changes nothing
    EXPECT_EQ(got->mask_prob, got_run->mask_prob);
    const PredictorOutput rt =
        *BaselinePredictor(BaselineKind::kRayTracing, *projector_, 5).Predict(in);
    for (int k = 0; k < 5; ++k) {
      for (size_t i = 0; i < rt.ranges[k].size(); ++i) {
        const bool kept = got->mask_prob[k][i] >= m.network.mask_threshold;
        ASSERT_EQ(kept, rt.ranges[k][i] > 0) << k << " " << i;
        if (kept) {
          ASSERT_NEAR(got->ranges[k][i], rt.ranges[k][i], 1e-4f * rt.ranges[k][i]);
        }
      }
    }
  }
  // A batch is mapped window by window, as the network maps it (the skipped network's outputs
  // come from tables built once: Engine::constant_prior_outputs).
  EXPECT_NE((*engine)->constant_prior_outputs(), nullptr);
  EXPECT_EQ((*engine_run)->constant_prior_outputs(), nullptr);
  {
    const PredictorInput a = Window(true, 1);
    const PredictorInput b = Window(false, 2);
    const std::vector<const PredictorInput*> both = {&a, &b};
    const absl::StatusOr<std::vector<PredictorOutput>> batch = served.PredictBatch(both);
    const absl::StatusOr<std::vector<PredictorOutput>> batch_run = served_run.PredictBatch(both);
    ASSERT_TRUE(batch.ok() && batch_run.ok());
    ASSERT_EQ(batch->size(), 2u);
    for (size_t w = 0; w < 2; ++w) {
      EXPECT_EQ((*batch)[w].ranges, (*batch_run)[w].ranges) << w;
      EXPECT_EQ((*batch)[w].mask_prob, (*batch_run)[w].mask_prob) << w;
    }
  }
  // With a bias in the zero output layer, the logits are that bias: skipping still changes
  // nothing, and the bias shows in the answer.
  const PredictorInput in = Window(true, 1);
  const absl::StatusOr<PredictorOutput> zero_bias = served_run.Predict(in);
  {
    torch::NoGradGuard no_grad;
    net->output_layer->conv->bias.fill_(0.25);
  }
  ASSERT_TRUE(SaveModel(path, m, net).ok());
  engine = Engine::Load(path);
  engine_run = Engine::Load(path, run_network);
  ASSERT_TRUE(engine.ok() && engine_run.ok());
  const absl::StatusOr<PredictorOutput> skipped = EnginePredictor(engine->get()).Predict(in);
  const absl::StatusOr<PredictorOutput> run = EnginePredictor(engine_run->get()).Predict(in);
  ASSERT_TRUE(zero_bias.ok() && skipped.ok() && run.ok());
  EXPECT_TRUE((*engine)->network_skipped());
  EXPECT_EQ(skipped->ranges, run->ranges);
  EXPECT_EQ(skipped->mask_prob, run->mask_prob);
  EXPECT_NE(skipped->ranges, zero_bias->ranges);
}
TEST_F(FusionTest, TrainingLowersTheCostOfTheChoiceOnItsOwnWindows) {
  FusionExampleOptions eo;
  eo.pixels_per_step = 3000;
  absl::StatusOr<FusionExamples> e = CollectFusionExamples(drive_, *projector_, eo);
  ASSERT_TRUE(e.ok()) << e.status();
  // 3 windows, with poses and by ICP, 5 steps.
  EXPECT_EQ(e->rows, 3 * 2 * 5 * 3000);
  ASSERT_EQ(e->costs.size(), static_cast<size_t>(e->rows) * kFusionChoices);
  ASSERT_EQ(e->features.size(), static_cast<size_t>(e->rows) * kFusionFeatures);
  SelectorTrainingOptions so;
  so.iterations = 300;
  so.batch = 4096;
  absl::StatusOr<FusionSelector> s = TrainFusionSelector({&*e}, so);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_TRUE(s->Validate().ok());
  // The selector's mean cost on the training pixels is below that of always taking ray tracing
  // (or leaving the pixel empty where it has no point) and of always taking constant velocity.
  std::vector<float> row(kFusionFeatures);
  double chosen = 0, rt = 0, cv = 0;
  const std::vector<uint8_t> choices = SelectFusionChoices(*s, e->features);
  for (int64_t i = 0; i < e->rows; ++i) {
    const float* c = e->costs.data() + i * kFusionChoices;
    chosen += c[choices[i]] >= 0 ? c[choices[i]] : 1e9;
    rt += c[kChooseRayTracing] >= 0 ? c[kChooseRayTracing] : c[kChooseNothing];
    cv += c[kChooseConstantVelocity] >= 0 ? c[kChooseConstantVelocity] : c[kChooseNothing];
  }
  EXPECT_LT(chosen, 0.95 * std::min(rt, cv)) << chosen << " " << rt << " " << cv;
  absl::StatusOr<std::vector<FusionWindowResult>> r =
      EvaluateFusion(drive_, *projector_, *s, true, 5, 5);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->size(), 3u);
  for (const FusionWindowResult& w : *r) {
    for (int m = 0; m < kFusionMethods; ++m) ASSERT_EQ(w.chamfer[m].size(), 5u);
  }
}

TEST_F(FusionTest, ExamplesAreTheChoicesTheServedSelectorMakes) {
  FusionExampleOptions eo;
  eo.pixels_per_step = 50;
  eo.with_icp = false;
  eo.constant_velocity_steps = 3;
  eo.full_choice_weight = 2;
  absl::StatusOr<FusionExamples> e = CollectFusionExamples(drive_, *projector_, eo);
  ASSERT_TRUE(e.ok()) << e.status();
  // 3 windows with poses: frames 1-3 sample 50 pixels without a constant-velocity point each,
  // frames 4-5 twice as many among all.
  ASSERT_EQ(e->rows, 3 * (3 * 50 + 2 * 100));
  for (int w = 0; w < 3; ++w) {
    for (int64_t r = 0; r < 350; ++r) {
      const int64_t row = w * 350 + r;
      const float* f = e->features.data() + row * kFusionFeatures;
      const float* cost = e->costs.data() + row * kFusionChoices;
      EXPECT_GT(f[1] + f[2], 0.0f) << row;  // some candidate
      if (r < 150) {                        // the kept frames: never a constant-velocity point
        ASSERT_LE(f[0], 0.0f) << row;
        ASSERT_LT(cost[kChooseConstantVelocity], 0.0f) << row;
      }
    }
  }
  // Windows that constant velocity alone answers give nothing.
  eo.constant_velocity_below_m = 1e3f;
  e = CollectFusionExamples(drive_, *projector_, eo);
  ASSERT_TRUE(e.ok()) << e.status();
  EXPECT_EQ(e->rows, 0);
}

}  // namespace
}  // namespace lidarcast
