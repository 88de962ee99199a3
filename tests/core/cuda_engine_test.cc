// The CUDA engine (cuda_forward.h). The batch-size ladder and device descriptions are checked
// everywhere; the engine itself only where a GPU is visible (scripts/gpu/run.sh runs this suite
// on the GPU machine), against the CPU engine on the same weights.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <thread>

#include "lidarcast/predict/cuda_forward.h"
#include "lidarcast/predict/engine.h"
#include "model_test_util.h"

namespace lidarcast {
namespace {

using testing::MaxRelative;

TEST(CudaForward, CapturesALadderOfBatchSizesEndingAtTheLargest) {
  EXPECT_EQ(CapturedBatchSizes(1), (std::vector<int64_t>{1}));
  EXPECT_EQ(CapturedBatchSizes(5), (std::vector<int64_t>{1, 2, 3, 4, 5}));
  EXPECT_EQ(CapturedBatchSizes(32), (std::vector<int64_t>{1, 2, 3, 4, 6, 8, 12, 16, 24, 32}));
  EXPECT_EQ(CapturedBatchSizes(64).back(), 64);
  EXPECT_EQ(CapturedBatchSizes(64).size(), 12u);
  EXPECT_TRUE(CapturedBatchSizes(0).empty());
}

TEST(CudaForward, PadsABatchToTheNextCapturedSizeWastingAtMostAThird) {
  EXPECT_EQ(PaddedBatchSize(1, 32), 1);
  EXPECT_EQ(PaddedBatchSize(5, 32), 6);
  EXPECT_EQ(PaddedBatchSize(9, 32), 12);
  EXPECT_EQ(PaddedBatchSize(25, 32), 32);
  EXPECT_EQ(PaddedBatchSize(40, 32), 40);  // beyond the largest: its own size
  for (int64_t b = 1; b <= 64; ++b) {
    const int64_t padded = PaddedBatchSize(b, 64);
    EXPECT_GE(padded, b);
    EXPECT_LE(2 * padded, 3 * b) << b;  // padding is at most a third of the padded batch
  }
}

TEST(CudaForward, DescribesTheCpu) {
  const DeviceDescription cpu = DescribeDevice("cpu");
  EXPECT_FALSE(cpu.name.empty());
  EXPECT_GT(cpu.memory_bytes, 0);
}

TEST(CudaForward, IsUnavailableWithoutCuda) {
  if (torch::cuda::is_available()) GTEST_SKIP() << "a GPU is visible";
  EngineOptions options;
  options.device = "cuda";
  EXPECT_EQ(Engine::FromModel(testing::RandomSmallModel(1), options).status().code(),
            absl::StatusCode::kFailedPrecondition);
#if !LIDARCAST_WITH_CUDA
  EXPECT_EQ(CudaForward::Create({}, 0, {1, 5, 16, 128}, 0, {}, 8, {}).status().code(),
            absl::StatusCode::kUnimplemented);
#endif
}

class CudaEngineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!torch::cuda::is_available()) GTEST_SKIP() << "no GPU visible";
  }
  static LoadedModel Model() { return testing::RandomSmallModel(8); }
  static std::unique_ptr<Engine> Make(const EngineOptions& options) {
    absl::StatusOr<std::unique_ptr<Engine>> e = Engine::FromModel(Model(), options);
    EXPECT_TRUE(e.ok()) << e.status();
    return e.ok() ? std::move(*e) : nullptr;
  }
};

TEST_F(CudaEngineTest, GraphedAndEagerPassesEqualTheCpuEngine) {
  EngineOptions cpu_options;
  cpu_options.onednn_graph = false;
  std::unique_ptr<Engine> cpu = Make(cpu_options);
  ASSERT_NE(cpu, nullptr);
  const NetworkConfig& c = cpu->metadata().network;
  for (bool graphs : {true, false}) {
    EngineOptions options;
    options.device = "cuda";
    options.cuda_graphs = graphs;
    options.max_batch_size = 8;
    options.warm_batch_sizes = {1, 4};
    std::unique_ptr<Engine> gpu = Make(options);
    ASSERT_NE(gpu, nullptr);
    EXPECT_EQ(gpu->network_path(), graphs ? "fast+cuda-graphs" : "fast") << gpu->cuda_graph_error();
    EXPECT_EQ(gpu->cuda_graph_error(), "");
    EXPECT_NE(gpu->device_name().find_first_not_of(' '), std::string::npos);
    // 3 and 5 are padded (to 3 and 6), 4 was warmed, 8 is captured on first use, 11 is beyond.
    for (int64_t batch : {1, 3, 4, 5, 8, 11}) {
      const torch::Tensor past = testing::RandomWindow(batch, c, 30 + batch).squeeze(1);
      absl::StatusOr<EnginePrediction> want = cpu->Predict(past, {0, true});
      absl::StatusOr<EnginePrediction> got = gpu->Predict(past, {0, true});
      ASSERT_TRUE(want.ok() && got.ok()) << want.status() << got.status();
      ASSERT_TRUE(got->range.device().is_cpu());
      ASSERT_EQ(got->range.sizes(), want->range.sizes()) << batch;
      EXPECT_LT(MaxRelative(got->range, want->range), 1e-3) << "graphs " << graphs << " b" << batch;
      EXPECT_LT((got->mask_prob - want->mask_prob).abs().max().item<float>(), 1e-3);
      EXPECT_LT(MaxRelative(got->points, want->points), 1e-3);
    }
    // A second call on the same captured size sees its own input, not the last one.
    const torch::Tensor a = testing::RandomWindow(2, c, 50).squeeze(1);
    const torch::Tensor b = testing::RandomWindow(2, c, 51).squeeze(1);
    const torch::Tensor ra = gpu->Predict(a)->range;
    const torch::Tensor rb = gpu->Predict(b)->range;
    EXPECT_LT(MaxRelative(ra, cpu->Predict(a)->range), 1e-3);
    EXPECT_LT(MaxRelative(rb, cpu->Predict(b)->range), 1e-3);
  }
}

TEST_F(CudaEngineTest, RollsOutBeyondFAndTakesDeviceInputs) {
  EngineOptions options;
  options.device = "cuda";
  std::unique_ptr<Engine> gpu = Make(options);
  std::unique_ptr<Engine> cpu = Make({});
  ASSERT_NE(gpu, nullptr);
  const torch::Tensor past = testing::RandomWindow(2, gpu->metadata().network, 60).squeeze(1);
  absl::StatusOr<EnginePrediction> want = cpu->Predict(past, {12, false});
  absl::StatusOr<EnginePrediction> got = gpu->Predict(past, {12, false});
  ASSERT_TRUE(want.ok() && got.ok()) << want.status() << got.status();
  EXPECT_EQ(got->range.size(1), 12);
  EXPECT_TRUE(got->range.device().is_cpu());
  EXPECT_LT(MaxRelative(got->range, want->range), 1e-2);
  absl::StatusOr<EnginePrediction> from_device = gpu->Predict(past.to(torch::kCUDA));
  ASSERT_TRUE(from_device.ok()) << from_device.status();
  EXPECT_LT(MaxRelative(from_device->range, cpu->Predict(past)->range), 1e-3);
}

TEST_F(CudaEngineTest, ConcurrentCallersOnSeveralStreamsGetTheirOwnAnswers) {
  EngineOptions options;
  options.device = "cuda";
  options.cuda_streams = 3;
  options.max_batch_size = 4;
  options.warm_batch_sizes = {1, 2, 3, 4};
  std::unique_ptr<Engine> gpu = Make(options);
  std::unique_ptr<Engine> cpu = Make({});
  ASSERT_NE(gpu, nullptr);
  const NetworkConfig& c = gpu->metadata().network;
  std::vector<torch::Tensor> inputs, expected, got(12);
  for (int i = 0; i < 12; ++i) {
    inputs.push_back(testing::RandomWindow(1 + i % 4, c, 70 + i).squeeze(1));
    expected.push_back(cpu->Predict(inputs[i])->range);
  }
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int i = t; i < 12; i += 4) got[i] = gpu->Predict(inputs[i])->range;
    });
  }
  for (auto& t : threads) t.join();
  for (int i = 0; i < 12; ++i) EXPECT_LT(MaxRelative(got[i], expected[i]), 1e-3) << i;
}

TEST_F(CudaEngineTest, ReducedPrecisionsStayCloseToFp32) {
  EngineOptions fp32;
  fp32.device = "cuda";
  std::unique_ptr<Engine> reference = Make(fp32);
  ASSERT_NE(reference, nullptr);
  const torch::Tensor past = testing::RandomWindow(4, reference->metadata().network, 80).squeeze(1);
  const torch::Tensor want = reference->Predict(past)->range;
  for (const char* precision : {"bf16", "fp16"}) {
    EngineOptions options = fp32;
    options.precision = precision;
    std::unique_ptr<Engine> gpu = Make(options);
    ASSERT_NE(gpu, nullptr);
    EXPECT_LT(MaxRelative(gpu->Predict(past)->range, want), 5e-2) << precision;
  }
}

}  // namespace
}  // namespace lidarcast
