#include "lidarcast/train/trainer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/io/kitti_sequence.h"
#include "lidarcast/network/model_file.h"
#include "lidarcast/predict/baselines.h"
#include "lidarcast/predict/engine_predictor.h"
#include "lidarcast/sim/sequence_simulation.h"
#include "lidarcast/train/window_dataset.h"
#include "model_test_util.h"
#include "test_paths.h"

namespace lidarcast {
namespace {

class TrainerTest : public testing::TempDirTest {
 protected:
  void SetUp() override {
    TempDirTest::SetUp();
    sim::SimulationConfig s;
    s.town = *sim::TownPreset("town");
    s.sensor = *SensorPreset("hdl64e");
    s.sensor.name = "small";
    s.sensor.height = 16;
    s.sensor.width = 128;
    s.lidar = sim::DefaultLidarModel(s.sensor);
    s.frames = 14;
    s.warmup_s = 1.0;
    for (const char* id : {"00", "01"}) {
      s.seed = id[1];
      ASSERT_TRUE(sim::SimulateSequence(s, dir() / "data" / "sequences" / id).ok());
    }
    config_.dataset = dir() / "data";
    config_.train_sequences = {"00"};
    config_.val_sequences = {"01"};
    config_.network = SmallNetworkConfig();
    config_.sensor = s.sensor;
    config_.out_dir = dir() / "run";
    config_.batch_size = 2;
    config_.accumulation = 1;
    config_.epochs = 2;
    config_.learning_rate = 3e-3;
  }
  TrainConfig config_;
};

TEST_F(TrainerTest, TrainsWritesModelsAndLogsAndResumes) {
  absl::StatusOr<TrainResult> first = Train(config_, {});
  ASSERT_TRUE(first.ok()) << first.status();
  ASSERT_EQ(first->epochs.size(), 2u);
  EXPECT_LT(first->epochs[1].train_loss, first->epochs[0].train_loss);
  for (const char* f :
       {"best.lcm", "last.lcm", "checkpoint.lcm", "optimizer.pt", "log.csv", "log.json"}) {
    EXPECT_TRUE(std::filesystem::exists(config_.out_dir / f)) << f;
  }
  absl::StatusOr<LoadedModel> best = LoadModel(config_.out_dir / "best.lcm");
  ASSERT_TRUE(best.ok()) << best.status();
  EXPECT_EQ(best->metadata.provenance.losses, "range 1, mask 1, chamfer 0");

  TrainConfig more = config_;
  more.epochs = 3;
  more.resume = true;
  absl::StatusOr<TrainResult> resumed = Train(more, {});
  ASSERT_TRUE(resumed.ok()) << resumed.status();
  ASSERT_EQ(resumed->epochs.size(), 3u);
  EXPECT_EQ(resumed->epochs[0].train_loss, first->epochs[0].train_loss);
  EXPECT_EQ(resumed->epochs[2].epoch, 3);
}

TEST_F(TrainerTest, InterruptCheckpointsMidEpoch) {
  std::atomic<bool> stop{false};
  int batches = 0;
  absl::StatusOr<TrainResult> r = Train(
      config_,
      [&](const TrainProgress& p) {
        if (std::string(p.phase) == "train" && ++batches == 2) stop = true;
      },
      &stop);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(r->interrupted);
  EXPECT_TRUE(r->epochs.empty());
  TrainConfig again = config_;
  again.resume = true;
  int resumed_batches = 0;
  int64_t first_batch = -1;
  absl::StatusOr<TrainResult> rest = Train(again, [&](const TrainProgress& p) {
    if (std::string(p.phase) == "train" && p.epoch == 1) {
      if (first_batch < 0) first_batch = p.batch;
      ++resumed_batches;
    }
  });
  ASSERT_TRUE(rest.ok()) << rest.status();
  EXPECT_EQ(first_batch, 3);  // continues after the two batches done before the interrupt
  EXPECT_EQ(rest->epochs.size(), 2u);
}

// A model that refines the ray-tracing baseline, started from a model without a prior, predicts
// exactly that baseline before it learns; with learning its output layer moves off zero.
TEST_F(TrainerTest, APriorModelStartsAsItsBaselineAndLearns) {
  config_.epochs = 1;
  ASSERT_TRUE(Train(config_, {}).ok());
  TrainConfig with_prior = config_;
  with_prior.network.prior = PriorKind::kRayTracing;
  with_prior.init_model = config_.out_dir / "best.lcm";
  with_prior.out_dir = dir() / "prior";
  with_prior.learning_rate = 0.0;
  ASSERT_TRUE(Train(with_prior, {}).ok());
  absl::StatusOr<std::unique_ptr<Engine>> engine = Engine::Load(with_prior.out_dir / "best.lcm");
  ASSERT_TRUE(engine.ok()) << engine.status();
  EXPECT_EQ((*engine)->metadata().network.prior, PriorKind::kRayTracing);

  const KittiSequence seq = *KittiSequence::Open(config_.dataset, "00");
  const std::vector<Pose> poses = seq.lidar_poses();
  const RangeProjector projector = *RangeProjector::Create(config_.sensor);
  PredictorInput window;
  for (int f = 0; f < 5; ++f) {
    window.past_ranges.push_back(projector.Project(*seq.Scan(f), {false}).range);
    window.past_poses.push_back(poses[f]);
  }
  const PredictorOutput baseline =
      *BaselinePredictor(BaselineKind::kRayTracing, projector, 5).Predict(window);
  absl::StatusOr<PredictorOutput> refined = EnginePredictor(engine->get()).Predict(window);
  ASSERT_TRUE(refined.ok()) << refined.status();
  for (int f = 0; f < 5; ++f) {
    for (size_t i = 0; i < baseline.ranges[f].size(); ++i) {
      const bool has_point = baseline.ranges[f][i] > 0;
      ASSERT_EQ(refined->mask_prob[f][i] >= 0.5f, has_point) << "frame " << f << " pixel " << i;
      if (has_point) {
        ASSERT_NEAR(refined->ranges[f][i],
                    std::clamp(baseline.ranges[f][i], config_.network.min_range_m,
                               config_.network.max_range_m),
                    1e-3);
      }
    }
  }

  with_prior.learning_rate = 3e-3;
  with_prior.out_dir = dir() / "prior_learning";
  absl::StatusOr<TrainResult> learned = Train(with_prior, {});
  ASSERT_TRUE(learned.ok()) << learned.status();
  EXPECT_TRUE(std::isfinite(learned->epochs[0].val_loss));
  absl::StatusOr<LoadedModel> model = LoadModel(with_prior.out_dir / "last.lcm");
  ASSERT_TRUE(model.ok());
  EXPECT_GT(model->net->output_layer->conv->weight.abs().max().item<float>(), 0.0f);
}

// A folded model started from a narrower one computes exactly that model on the mean of each
// fold's columns, its answer repeated over the fold.
TEST_F(TrainerTest, AFoldedModelStartsAsTheNarrowerModelOnThePhaseMean) {
  LoadedModel narrow;
  narrow.metadata.network = config_.network;
  narrow.net = TCNet(config_.network);
  testing::RandomizeNet(narrow.net, 12);
  NetworkConfig folded_config = config_.network;
  folded_config.width *= 2;
  folded_config.column_fold = 2;
  TCNet folded(folded_config);
  ASSERT_TRUE(InitFromModel(folded, narrow).ok());
  folded->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor past = testing::RandomWindow(1, folded_config, 13).clamp_min(1.0);
  const torch::Tensor wide = folded->Logits(folded->Standardize(past));
  const torch::Tensor mean_past =
      past.view({1, 1, folded_config.past_frames, folded_config.height, -1, 2}).mean(-1);
  const torch::Tensor narrow_logits = narrow.net->Logits(narrow.net->Standardize(mean_past));
  const torch::Tensor expected = narrow_logits.repeat_interleave(2, -1);
  EXPECT_LT((UnfoldColumns(wide, 2) - expected).abs().max().item<float>(), 1e-4);

  LoadedModel other = narrow;
  other.metadata.network.column_fold = 4;
  EXPECT_FALSE(InitFromModel(folded, other).ok());
}

// Mirroring a window (columns reversed, poses seen in a mirror y -> -y) mirrors its ray-tracing
// prior: the augmentation's mirrored prior is the prior of the mirrored world.
TEST_F(TrainerTest, MirroredWindowHasTheMirroredPrior) {
  const KittiSequence seq = *KittiSequence::Open(config_.dataset, "00");
  const std::vector<Pose> poses = seq.lidar_poses();
  const RangeProjector projector = *RangeProjector::Create(config_.sensor);
  const int h = config_.sensor.height, w = config_.sensor.width;
  Eigen::Isometry3d mirror = Eigen::Isometry3d::Identity();
  mirror.linear()(1, 1) = -1;
  PredictorInput window, mirrored;
  for (int f = 0; f < 5; ++f) {
    std::vector<float> r = projector.Project(*seq.Scan(f + 3), {false}).range;
    window.past_ranges.push_back(r);
    for (int row = 0; row < h; ++row) std::reverse(r.begin() + row * w, r.begin() + (row + 1) * w);
    mirrored.past_ranges.push_back(r);
    window.past_poses.push_back(poses[f + 3]);
    mirrored.past_poses.push_back(mirror * poses[f + 3] * mirror);
  }
  const BaselinePredictor rt(BaselineKind::kRayTracing, projector, 5);
  const PredictorOutput a = *rt.Predict(window), b = *rt.Predict(mirrored);
  WindowBatch batch;
  batch.past = torch::zeros({1, 5, h, w});
  batch.future = torch::zeros({1, 5, h, w});
  batch.prior = torch::empty({1, 5, h, w});
  for (int f = 0; f < 5; ++f)
    std::memcpy(batch.prior[0][f].data_ptr<float>(), a.ranges[f].data(), h * w * sizeof(float));
  const WindowBatch flipped = MirroredBatch(batch);
  int64_t differ = 0, points = 0;
  for (int f = 0; f < 5; ++f) {
    const torch::Tensor want = flipped.prior[0][f].contiguous();
    const float* p = want.data_ptr<float>();
    for (int64_t i = 0; i < h * w; ++i) {
      points += p[i] > 0;
      differ += std::abs(p[i] - b.ranges[f][i]) > 1e-3f;
    }
  }
  ASSERT_GT(points, 1000);
  // Ties at pixel borders may fall either way in float arithmetic; nothing more.
  EXPECT_LT(static_cast<double>(differ) / points, 0.01);
  EXPECT_TRUE(torch::equal(MirroredBatch(flipped).prior, batch.prior));
}

// The Chamfer weight of a pixel: a prior point on the truth weighs 0, one 2 m off weighs 4, one
// far off is capped; a true point the prior misses weighs its squared distance to the prior.
TEST(PixelChamferWeights, AreSquaredDistancesToTheOtherCloud) {
  SensorConfig s = *SensorPreset("hdl64e");
  s.height = 16;
  s.width = 128;
  const RangeProjector projector = *RangeProjector::Create(s);
  std::vector<float> prior(16 * 128, -1.0f), truth(16 * 128, -1.0f);
  const int a = 5 * 128 + 10, b = 5 * 128 + 40, c = 9 * 128 + 70, d = 9 * 128 + 71;
  prior[a] = truth[a] = 10.0f;  // the same point
  prior[b] = 12.0f;             // 2 m behind the truth's point
  truth[b] = 10.0f;
  prior[c] = 80.0f;  // far from everything
  truth[d] = 10.0f;  // missed by the prior
  const std::vector<float> w = PixelChamferWeights(projector, prior, truth);
  EXPECT_NEAR(w[a], 0.0f, 1e-6);
  EXPECT_NEAR(w[b], 4.0f, 1e-3);
  EXPECT_EQ(w[c], kMaxPriorDistance);
  EXPECT_GT(w[d], 1.0f);
  EXPECT_LE(w[d], kMaxPriorDistance);
  EXPECT_EQ(w[0], 0.0f);
  EXPECT_EQ(PixelChamferWeights(projector, std::vector<float>(prior.size(), -1.0f), truth)[d],
            0.0f);  // nothing to measure against
}

// --zero_output: a refiner fine-tuned from another refiner begins as exactly its prior.
TEST_F(TrainerTest, ZeroOutputStartsAsThePrior) {
  TrainConfig first = config_;
  first.network.prior = PriorKind::kRayTracing;
  first.epochs = 1;
  ASSERT_TRUE(Train(first, {}).ok());
  TrainConfig again = first;
  again.init_model = first.out_dir / "last.lcm";
  again.out_dir = dir() / "again";
  again.zero_output = true;
  again.learning_rate = 0.0;
  ASSERT_TRUE(Train(again, {}).ok());
  absl::StatusOr<LoadedModel> model = LoadModel(again.out_dir / "last.lcm");
  ASSERT_TRUE(model.ok());
  EXPECT_EQ(model->net->output_layer->conv->weight.abs().max().item<float>(), 0.0f);
  absl::StatusOr<LoadedModel> started = LoadModel(first.out_dir / "last.lcm");
  EXPECT_GT(started->net->output_layer->conv->weight.abs().max().item<float>(), 0.0f);
}

TEST_F(TrainerTest, TimeLimitStopsWithACheckpointAndAModel) {
  TrainConfig timed = config_;
  timed.max_minutes = 1e-9;  // passes during the first batch
  int batches = 0;
  absl::StatusOr<TrainResult> r = Train(timed, [&](const TrainProgress& p) {
    if (std::string(p.phase) == "train") ++batches;
  });
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(r->time_limit_reached);
  EXPECT_TRUE(r->interrupted);
  EXPECT_EQ(batches, 1);
  EXPECT_TRUE(LoadModel(config_.out_dir / "last.lcm").ok());
  TrainConfig again = config_;
  again.resume = true;
  int64_t first_batch = -1;
  absl::StatusOr<TrainResult> rest = Train(again, [&](const TrainProgress& p) {
    if (std::string(p.phase) == "train" && first_batch < 0) first_batch = p.batch;
  });
  ASSERT_TRUE(rest.ok()) << rest.status();
  EXPECT_EQ(first_batch, 2);
  EXPECT_FALSE(rest->time_limit_reached);
}

TEST_F(TrainerTest, RefusesDevicesItCannotUse) {
  TrainConfig bad = config_;
  bad.device = "tpu";
  EXPECT_EQ(Train(bad, {}).status().code(), absl::StatusCode::kInvalidArgument);
  if (!torch::cuda::is_available()) {
    bad.device = "cuda";
    EXPECT_EQ(Train(bad, {}).status().code(), absl::StatusCode::kFailedPrecondition);
  }
}

TEST_F(TrainerTest, TrainsOnRecordedDrivesAsOnTheSequencesOfADataset) {
  config_.epochs = 1;
  absl::StatusOr<TrainResult> sequences = Train(config_, {});
  ASSERT_TRUE(sequences.ok()) << sequences.status();
  TrainConfig drives = config_;
  drives.dataset.clear();
  drives.train_sequences.clear();
  drives.val_sequences.clear();
  drives.train_drives = {dir() / "data" / "sequences" / "00"};
  drives.val_drives = {dir() / "data" / "sequences" / "01"};
  drives.out_dir = dir() / "run_drives";
  absl::StatusOr<TrainResult> recorded = Train(drives, {});
  ASSERT_TRUE(recorded.ok()) << recorded.status();
  EXPECT_EQ(recorded->epochs[0].train_loss, sequences->epochs[0].train_loss);
  EXPECT_EQ(recorded->epochs[0].val_loss, sequences->epochs[0].val_loss);
  drives.val_drives.clear();
  EXPECT_EQ(Train(drives, {}).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(TrainerTest, RefusesMismatchedSetups) {
  TrainConfig bad = config_;
  bad.sensor.width = 256;
  EXPECT_FALSE(Train(bad, {}).ok());
  bad = config_;
  bad.resume = true;
  bad.out_dir = dir() / "empty";
  EXPECT_EQ(Train(bad, {}).status().code(), absl::StatusCode::kNotFound);
  bad = config_;
  bad.train_sequences = {"07"};
  EXPECT_FALSE(Train(bad, {}).ok());
}

}  // namespace
}  // namespace lidarcast
