#include "lidarcast/predict/engine.h"

#include <gtest/gtest.h>

#include <thread>

#include "lidarcast/network/caching_cpu_allocator.h"
#include "lidarcast/network/fast_tcnet.h"
#include "lidarcast/network/onednn_tcnet.h"
#include "lidarcast/predict/engine_predictor.h"
#include "model_test_util.h"

namespace lidarcast {
namespace {

using testing::MaxRelative;

TEST(FastTCNet, EqualsThePlainForward) {
  for (NormKind norm : {NormKind::kBatch, NormKind::kGroup, NormKind::kNone}) {
    for (bool circular : {true, false}) {
      TCNet net = testing::RandomSmallNet(norm, circular, 4);
      torch::NoGradGuard no_grad;
      const torch::Tensor x = net->Standardize(testing::RandomWindow(2, net->config(), 5));
      const torch::Tensor plain = net->Logits(x);
      for (bool onednn : {true, false}) {
        // Channels-last (the CUDA layout) is asked of the ATen path; oneDNN ignores it.
        for (bool channels_last : {false, true}) {
          absl::StatusOr<FastTCNet> fast =
              FastTCNet::Build(net, torch::kCPU, {onednn, torch::kFloat, channels_last});
          ASSERT_TRUE(fast.ok()) << fast.status();
          EXPECT_LT(MaxRelative(fast->Logits(x), plain), 1e-4)
              << NormKindName(norm) << " circular " << circular << " onednn " << onednn
              << " channels_last " << channels_last;
        }
      }
    }
  }
}

// Column fold: channel c * fold + phase holds column w * fold + phase, and unfolding inverts it.
TEST(ColumnFold, ChannelsHoldNeighbouringColumnsAndUnfoldInverts) {
  const torch::Tensor x = torch::arange(2 * 3 * 2 * 4 * 8, torch::kFloat).view({2, 3, 2, 4, 8});
  const torch::Tensor folded = FoldColumns(x, 4);
  ASSERT_EQ(folded.sizes().vec(), (std::vector<int64_t>{2, 12, 2, 4, 2}));
  for (int c = 0; c < 3; ++c)
    for (int phase = 0; phase < 4; ++phase)
      for (int w = 0; w < 2; ++w)
        EXPECT_EQ(folded[1][c * 4 + phase][1][2][w].item<float>(),
                  x[1][c][1][2][w * 4 + phase].item<float>());
  EXPECT_TRUE(torch::equal(UnfoldColumns(folded, 4), x));
  EXPECT_TRUE(torch::equal(FoldColumns(x, 1), x));
}

TEST(ColumnFold, FastPathEqualsPlainForwardAndAnswersAtFullWidth) {
  NetworkConfig c = SmallNetworkConfig();
  c.column_fold = 2;
  c.prior = PriorKind::kRayTracing;
  ASSERT_TRUE(c.Validate().ok());
  TCNet net(c);
  testing::RandomizeNet(net, 8);
  torch::NoGradGuard no_grad;
  const torch::Tensor past = testing::RandomWindow(2, c, 9);
  const torch::Tensor prior = past.select(1, 0) + 0.5;
  const torch::Tensor x = net->Standardize(past, prior);
  EXPECT_EQ(x.size(1), 4);
  EXPECT_EQ(x.size(4), c.width / 2);
  const TCNetOutput y = net->forward(past, prior);
  EXPECT_EQ(y.range.sizes().vec(), (std::vector<int64_t>{2, c.future_frames(), c.height, c.width}));
  absl::StatusOr<FastTCNet> fast = FastTCNet::Build(net, torch::kCPU);
  ASSERT_TRUE(fast.ok()) << fast.status();
  EXPECT_LT(MaxRelative(fast->Logits(x), net->Logits(x)), 1e-4);
  NetworkConfig bad = c;
  bad.width = 144;  // not a multiple of fold x 16
  EXPECT_FALSE(bad.Validate().ok());
  bad = c;
  bad.column_fold = 0;
  EXPECT_FALSE(bad.Validate().ok());
  absl::StatusOr<NetworkConfig> back = NetworkConfigFromJson(NetworkConfigToJson(c));
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->column_fold, 2);
}

TEST(FastTCNet, FoldingBatchNormLeavesOutputsUnchanged) {
  // The default architecture's stage shapes, at a size a test can run.
  NetworkConfig c = DefaultNetworkConfig();
  c.height = 32;
  c.width = 1024;
  c.channels = {4, 8, 8, 16, 16, 32};
  c.skip_channels = {8, 16};
  TCNet net(c);
  testing::RandomizeNet(net, 6);
  torch::NoGradGuard no_grad;
  const torch::Tensor x = net->Standardize(testing::RandomWindow(1, c, 7));
  absl::StatusOr<FastTCNet> fast = FastTCNet::Build(net, torch::kCPU);
  ASSERT_TRUE(fast.ok());
  EXPECT_LT(MaxRelative(fast->Logits(x), net->Logits(x)), 1e-4);
}

TEST(FastTCNet, NeedsEvalMode) {
  TCNet net(SmallNetworkConfig());
  net->train();
  EXPECT_FALSE(FastTCNet::Build(net, torch::kCPU).ok());
}

class EngineTest : public ::testing::Test {
 protected:
  static LoadedModel Model() { return testing::RandomSmallModel(8); }
};

TEST_F(EngineTest, FastAndPlainEnginesAgree) {
  EngineOptions plain_options;
  plain_options.fast_path = false;
  auto plain = Engine::FromModel(Model(), plain_options);
  ASSERT_TRUE(plain.ok());
  EXPECT_EQ((*plain)->network_path(), "plain");
  for (bool graph : {true, false}) {
    EngineOptions options;
    options.onednn_graph = graph;
    auto fast = Engine::FromModel(Model(), options);
    ASSERT_TRUE(fast.ok());
    EXPECT_EQ((*fast)->network_path(), graph && OneDnnGraphAvailable() ? "onednn-graph" : "fast");
    const torch::Tensor past = testing::RandomWindow(3, (*fast)->metadata().network, 9).squeeze(1);
    absl::StatusOr<EnginePrediction> a = (*plain)->Predict(past);
    absl::StatusOr<EnginePrediction> b = (*fast)->Predict(past, {0, true});
    ASSERT_TRUE(a.ok() && b.ok()) << a.status() << b.status();
    EXPECT_EQ(b->range.sizes(), (std::vector<int64_t>{3, 5, 16, 128}));
    EXPECT_LT(MaxRelative(b->range, a->range), 1e-4) << (*fast)->network_path();
    EXPECT_LT((b->mask_prob - a->mask_prob).abs().max().item<float>(), 1e-4);
    EXPECT_TRUE(torch::allclose(torch::sigmoid(b->mask_logits), b->mask_prob));
    ASSERT_EQ(b->points.sizes(), (std::vector<int64_t>{3, 5, 16, 128, 3}));
    EXPECT_TRUE(torch::allclose(b->points.norm(2, -1), b->range, 1e-4, 1e-4));
  }
}

TEST_F(EngineTest, HorizonCutsOrRollsOut) {
  auto engine = Engine::FromModel(Model(), {});
  ASSERT_TRUE(engine.ok());
  const torch::Tensor past = testing::RandomWindow(1, (*engine)->metadata().network, 10).squeeze(1);
  const EnginePrediction five = *(*engine)->Predict(past);
  const EnginePrediction three = *(*engine)->Predict(past, {3, false});
  const EnginePrediction twelve = *(*engine)->Predict(past, {12, false});
  EXPECT_EQ(three.range.size(1), 3);
  EXPECT_EQ(twelve.range.size(1), 12);
  EXPECT_TRUE(torch::equal(three.range, five.range.narrow(1, 0, 3)));
  EXPECT_TRUE(torch::allclose(twelve.range.narrow(1, 0, 5), five.range));
  EXPECT_FALSE(torch::allclose(twelve.range.narrow(1, 5, 5), five.range));
}

TEST_F(EngineTest, Bf16OnTheCpuRunsOrIsRefusedAtLoad) {
  EngineOptions options;
  options.precision = "bf16";
  absl::StatusOr<std::unique_ptr<Engine>> engine = Engine::FromModel(Model(), options);
  if (!engine.ok()) {
    // Without AVX-512 LibTorch has no bf16 convolutions: refused now, not on the first request.
    EXPECT_FALSE(CpuHasAvx512Bf16());
    EXPECT_EQ(engine.status().code(), absl::StatusCode::kFailedPrecondition) << engine.status();
    return;
  }
  const torch::Tensor past = testing::RandomWindow(2, (*engine)->metadata().network, 3).squeeze(1);
  EXPECT_TRUE((*engine)->Predict(past).ok());
}

TEST_F(EngineTest, RejectsBadInputAndOptions) {
  auto engine = Engine::FromModel(Model(), {});
  ASSERT_TRUE(engine.ok());
  EXPECT_FALSE((*engine)->Predict(torch::zeros({1, 4, 16, 128})).ok());  // P = 4
  EXPECT_FALSE((*engine)->Predict(torch::zeros({1, 5, 16, 64})).ok());   // W = 64
  EXPECT_FALSE((*engine)->Predict(torch::zeros({0, 5, 16, 128})).ok());  // empty batch
  EXPECT_FALSE((*engine)->Predict(torch::zeros({1, 5, 16, 128}, torch::kDouble)).ok());
  EXPECT_FALSE((*engine)->Predict(torch::Tensor()).ok());
  EXPECT_FALSE((*engine)->Predict(torch::zeros({1, 5, 16, 128}), {1000, false}).ok());
  EngineOptions bad;
  bad.device = "tpu";
  EXPECT_FALSE(Engine::FromModel(Model(), bad).ok());
  bad.device = "cpu";
  bad.precision = "fp16";
  EXPECT_FALSE(Engine::FromModel(Model(), bad).ok());
  bad.precision = "int4";
  EXPECT_FALSE(Engine::FromModel(Model(), bad).ok());
}

// A model with a prior and its output layer at zero predicts the prior itself: the same ranges
// where the prior has points, masked out where it has none.
TEST_F(EngineTest, ModelWithZeroOutputLayerReturnsItsPrior) {
  LoadedModel m = Model();
  m.metadata.network.prior = PriorKind::kRayTracing;
  m.net = TCNet(m.metadata.network);
  testing::RandomizeNet(m.net, 11);
  {
    torch::NoGradGuard no_grad;
    m.net->output_layer->conv->weight.zero_();
    m.net->output_layer->conv->bias.zero_();
  }
  const NetworkConfig& c = m.metadata.network;
  const torch::Tensor past = testing::RandomWindow(2, c, 12).squeeze(1);
  const torch::Tensor prior = testing::RandomWindow(2, c, 13).squeeze(1);
  for (bool fast_path : {false, true}) {
    EngineOptions o;
    o.fast_path = fast_path;
    LoadedModel copy{m.metadata, TCNet(c)};
    ASSERT_TRUE(SetStateDict(copy.net, GetStateDict(m.net)).ok());
    auto engine = Engine::FromModel(std::move(copy), o);
    ASSERT_TRUE(engine.ok()) << engine.status();
    EXPECT_FALSE((*engine)->Predict(past).ok());                     // the prior is required
    EXPECT_FALSE((*engine)->Predict(past, {6, false}, prior).ok());  // at most F frames
    absl::StatusOr<EnginePrediction> y = (*engine)->Predict(past, {}, prior);
    ASSERT_TRUE(y.ok()) << y.status();
    const torch::Tensor has_point = prior > 0;
    EXPECT_TRUE(torch::allclose(y->range.masked_select(has_point), prior.masked_select(has_point)));
    EXPECT_TRUE(torch::equal(y->mask_prob >= 0.5, has_point)) << "fast path " << fast_path;
  }
}

// A window ICP cannot register (almost no points, no poses) still gets a prediction: the prior
// then assumes a sensor standing still, the same as identity poses would say.
TEST_F(EngineTest, PriorOfAWindowWithoutStructureAssumesAStillSensor) {
  LoadedModel m = Model();
  m.metadata.network.prior = PriorKind::kRayTracing;
  m.net = TCNet(m.metadata.network);
  testing::RandomizeNet(m.net, 14);
  auto engine = Engine::FromModel(std::move(m), {});
  ASSERT_TRUE(engine.ok()) << engine.status();
  const NetworkConfig& c = (*engine)->metadata().network;
  PredictorInput sparse;
  for (int p = 0; p < c.past_frames; ++p) {
    std::vector<float> r(static_cast<size_t>(c.height) * c.width, -1.0f);
    r[100] = r[101] = 12.0f;
    sparse.past_ranges.push_back(r);
  }
  const EnginePredictor predictor(engine->get());
  absl::StatusOr<PredictorOutput> unposed = predictor.Predict(sparse);
  ASSERT_TRUE(unposed.ok()) << unposed.status();
  PredictorInput posed = sparse;
  posed.past_poses.assign(c.past_frames, Pose::Identity());
  absl::StatusOr<PredictorOutput> still = predictor.Predict(posed);
  ASSERT_TRUE(still.ok()) << still.status();
  EXPECT_EQ(unposed->ranges, still->ranges);
}

TEST_F(EngineTest, ConcurrentCallersGetTheirOwnAnswers) {
  auto engine = Engine::FromModel(Model(), {});
  ASSERT_TRUE(engine.ok());
  const NetworkConfig& c = (*engine)->metadata().network;
  std::vector<torch::Tensor> inputs, expected(4), got(4);
  for (int i = 0; i < 4; ++i) inputs.push_back(testing::RandomWindow(1, c, 20 + i).squeeze(1));
  for (int i = 0; i < 4; ++i) expected[i] = (*engine)->Predict(inputs[i])->range;
  std::vector<std::thread> threads;
  for (int i = 0; i < 4; ++i) {
    threads.emplace_back([&, i] { got[i] = (*engine)->Predict(inputs[i])->range; });
  }
  for (auto& t : threads) t.join();
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(torch::allclose(got[i], expected[i])) << i;
}

}  // namespace
}  // namespace lidarcast

namespace lidarcast {
namespace {

TEST(CachingCpuAllocator, ReusesLargeBlocksAcrossForwards) {
  InstallCachingCpuAllocator();
  ASSERT_TRUE(CachingCpuAllocatorInstalled());
  const CachingCpuAllocatorStats before = GetCachingCpuAllocatorStats();
  for (int i = 0; i < 3; ++i) {
    torch::Tensor a = torch::ones({4, 1024, 1024});  // 16 MiB
    torch::Tensor b = a * 2;
    ASSERT_EQ(b.sum().item<double>(), 2.0 * 4 * 1024 * 1024);
  }
  const CachingCpuAllocatorStats after = GetCachingCpuAllocatorStats();
  EXPECT_GE(after.hits - before.hits, 4u);  // the 2nd and 3rd rounds reuse both blocks
  EXPECT_GT(after.cached_bytes, 0u);
  torch::Tensor small = torch::arange(10);  // below 1 MiB: the fallback allocator
  EXPECT_EQ(small.sum().item<int64_t>(), 45);
}

TEST(CachingCpuAllocator, ReleasesItsCacheAndKeepsToItsLimit) {
  InstallCachingCpuAllocator();
  { torch::Tensor a = torch::ones({4, 1024, 1024}); }  // 16 MiB freed into the cache
  ASSERT_GT(GetCachingCpuAllocatorStats().cached_bytes, 0u);
  EXPECT_GE(ReleaseCachingCpuAllocatorCache(), size_t{16} << 20);
  EXPECT_EQ(GetCachingCpuAllocatorStats().cached_bytes, 0u);
  SetCachingCpuAllocatorLimit(size_t{8} << 20);
  { torch::Tensor a = torch::ones({4, 1024, 1024}); }  // above the limit: not kept
  EXPECT_EQ(GetCachingCpuAllocatorStats().cached_bytes, 0u);
  { torch::Tensor a = torch::ones({1, 1024, 1024}); }  // 4 MiB: kept
  EXPECT_EQ(GetCachingCpuAllocatorStats().cached_bytes, size_t{4} << 20);
  SetCachingCpuAllocatorLimit(size_t{8} << 30);  // the default, for the tests after this one
  ReleaseCachingCpuAllocatorCache();
}

}  // namespace
}  // namespace lidarcast
