#include "lidarcast/network/onednn_tcnet.h"

#include <gtest/gtest.h>

#include <thread>

#include "absl/strings/str_cat.h"
#include "lidarcast/predict/engine.h"
#include "model_test_util.h"

namespace lidarcast {
namespace {

using testing::MaxRelative;

class OneDnnTCNetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!OneDnnGraphAvailable()) GTEST_SKIP() << "built without libdnnl-dev";
  }
};

TEST_F(OneDnnTCNetTest, EqualsThePlainForwardInFp32AndBf16) {
  for (NormKind norm : {NormKind::kBatch, NormKind::kNone}) {
    for (bool circular : {true, false}) {
      TCNet net = testing::RandomSmallNet(norm, circular, 4);
      const NetworkConfig& c = net->config();
      torch::NoGradGuard no_grad;
      for (int64_t batch : {1, 3}) {
        const torch::Tensor x = net->Standardize(testing::RandomWindow(batch, c, 5 + batch));
        const torch::Tensor plain = net->Logits(x);
        const std::string what =
            absl::StrCat(NormKindName(norm), " circular ", circular, " batch ", batch);
        absl::StatusOr<std::unique_ptr<OneDnnTCNet>> fp32 = OneDnnTCNet::Build(net, torch::kFloat);
        ASSERT_TRUE(fp32.ok()) << fp32.status();
        const torch::Tensor y = (*fp32)->Logits(x);
        ASSERT_EQ(y.sizes(), plain.sizes()) << what;
        EXPECT_LT(MaxRelative(y, plain), 1e-4) << what;
        absl::StatusOr<std::unique_ptr<OneDnnTCNet>> bf16 =
            OneDnnTCNet::Build(net, torch::kBFloat16);
        if (!CpuHasAvx512Bf16() && absl::IsUnimplemented(bf16.status())) continue;  // no AVX-512
        ASSERT_TRUE(bf16.ok()) << bf16.status();
        // bf16 keeps 8 bits of mantissa: a few per cent of the largest logit after 14 layers.
        EXPECT_LT(MaxRelative((*bf16)->Logits(x), plain), 5e-2) << what;
      }
    }
  }
}

TEST_F(OneDnnTCNetTest, PriorAndColumnFoldAndTheDefaultStageShapes) {
  NetworkConfig folded = SmallNetworkConfig();
  folded.column_fold = 2;
  folded.prior = PriorKind::kRayTracing;
  // The default architecture's stages (temporal kernels 2, 2, 2, 2, 1), at a size a test can run.
  NetworkConfig deep = DefaultNetworkConfig();
  deep.height = 32;
  deep.width = 1024;
  deep.channels = {4, 8, 8, 16, 16, 32};
  deep.skip_channels = {8, 16};
  for (const NetworkConfig& c : {folded, deep}) {
    ASSERT_TRUE(c.Validate().ok());
    TCNet net(c);
    testing::RandomizeNet(net, 8);
    torch::NoGradGuard no_grad;
    const torch::Tensor past = testing::RandomWindow(2, c, 9);
    const torch::Tensor prior =
        c.prior == PriorKind::kNone ? torch::Tensor() : past.select(1, 0) + 0.5;
    const torch::Tensor x = net->Standardize(past, prior);
    absl::StatusOr<std::unique_ptr<OneDnnTCNet>> graph = OneDnnTCNet::Build(net, torch::kFloat);
    ASSERT_TRUE(graph.ok()) << graph.status();
    EXPECT_LT(MaxRelative((*graph)->Logits(x), net->Logits(x)), 1e-4) << c.width;
  }
}

TEST_F(OneDnnTCNetTest, ABatchPastTheArenaBudgetRunsInChunksWithTheSameAnswers) {
  const NetworkConfig c = SmallNetworkConfig();
  TCNet net(c);
  testing::RandomizeNet(net, 12);
  torch::NoGradGuard no_grad;
  const torch::Tensor x = net->Standardize(testing::RandomWindow(5, c, 13));
  // A budget of one byte: every window on its own (plans of batch 1 only).
  absl::StatusOr<std::unique_ptr<OneDnnTCNet>> chunked = OneDnnTCNet::Build(net, torch::kFloat, 1);
  ASSERT_TRUE(chunked.ok()) << chunked.status();
  EXPECT_LT(MaxRelative((*chunked)->Logits(x), net->Logits(x)), 1e-4);
  EXPECT_EQ((*chunked)->plans_built(), 1);
}

TEST_F(OneDnnTCNetTest, RefusesWhatItCannotRun) {
  NetworkConfig c = SmallNetworkConfig();
  c.norm = NormKind::kGroup;
  TCNet grouped(c);
  grouped->eval();
  EXPECT_TRUE(absl::IsUnimplemented(OneDnnTCNet::Build(grouped, torch::kFloat).status()));
  TCNet training(SmallNetworkConfig());
  training->train();
  EXPECT_TRUE(absl::IsFailedPrecondition(OneDnnTCNet::Build(training, torch::kFloat).status()));
  TCNet net(SmallNetworkConfig());
  net->eval();
  EXPECT_TRUE(absl::IsInvalidArgument(OneDnnTCNet::Build(net, torch::kHalf).status()));
  absl::StatusOr<std::unique_ptr<OneDnnTCNet>> graph = OneDnnTCNet::Build(net, torch::kFloat);
  ASSERT_TRUE(graph.ok());
  const NetworkConfig& s = net->config();
  EXPECT_THROW((*graph)->Logits(torch::zeros({1, 1, s.past_frames, s.height, s.width + 16})),
               c10::Error);
  EXPECT_THROW((*graph)->Logits(torch::zeros({1, 2, s.past_frames, s.height, s.width})),
               c10::Error);
}

TEST_F(OneDnnTCNetTest, ConcurrentCallersOfDifferentBatchSizesGetTheirOwnAnswers) {
  const NetworkConfig c = SmallNetworkConfig();
  TCNet net(c);
  testing::RandomizeNet(net, 3);
  torch::NoGradGuard no_grad;
  absl::StatusOr<std::unique_ptr<OneDnnTCNet>> graph = OneDnnTCNet::Build(net, torch::kFloat);
  ASSERT_TRUE(graph.ok());
  EXPECT_EQ((*graph)->plans_built(), 1);  // batch 1, at Build
  std::vector<torch::Tensor> inputs, expected;
  for (int64_t batch : {1, 2, 3}) {
    inputs.push_back(net->Standardize(testing::RandomWindow(batch, c, 20 + batch)));
    expected.push_back(net->Logits(inputs.back()));
  }
  std::vector<int> failures(3, 0);
  std::vector<std::thread> threads;
  for (int t = 0; t < 3; ++t) {
    threads.emplace_back([&, t] {
      torch::NoGradGuard guard;
      for (int round = 0; round < 6; ++round) {
        const int i = (t + round) % 3;
        if (MaxRelative((*graph)->Logits(inputs[i]), expected[i]) > 1e-4) ++failures[t];
      }
    });
  }
  for (auto& thread : threads) thread.join();
  EXPECT_EQ(failures, std::vector<int>(3, 0));
  // Plans are reused: at most one per batch size per concurrent caller.
  EXPECT_GE((*graph)->plans_built(), 3);
  EXPECT_LE((*graph)->plans_built(), 9);
}

}  // namespace
}  // namespace lidarcast
