#include "lidarcast/network/tcnet.h"

#include <gtest/gtest.h>

namespace lidarcast {
namespace {

int64_t CountParameters(TCNet& net) {
  int64_t n = 0;
  for (const auto& p : net->parameters()) n += p.numel();
  return n;
}

TEST(NetworkConfig, DefaultHasThePapersParameterCountAndMacs) {
  const NetworkConfig c = DefaultNetworkConfig();
  ASSERT_TRUE(c.Validate().ok());
  EXPECT_EQ(c.ParameterCount(), 17012802);
  EXPECT_EQ(c.future_frames(), 5);
  // REFERENCE.md: 30.0 GMAC per forward at 64 x 2048.
  EXPECT_NEAR(c.Macs() / 1e9, 30.0, 0.15);
  TCNet net(c);
  EXPECT_EQ(CountParameters(net), 17012802);
}

TEST(NetworkConfig, ParameterCountMatchesTheModuleForOtherConfigs) {
  for (NormKind norm : {NormKind::kBatch, NormKind::kGroup, NormKind::kInstance, NormKind::kNone}) {
    NetworkConfig c = SmallNetworkConfig();
    c.norm = norm;
    c.input_xyz = norm == NormKind::kGroup;
    TCNet net(c);
    EXPECT_EQ(CountParameters(net), c.ParameterCount()) << NormKindName(norm);
  }
}

TEST(NetworkConfig, RejectsImpossibleArchitectures) {
  NetworkConfig c = DefaultNetworkConfig();
  c.width = 2000;  // not a multiple of 4^5
  EXPECT_NE(c.Validate().message().find("multiples"), absl::string_view::npos);
  c = DefaultNetworkConfig();
  c.temporal_kernels = {3, 3, 2, 1, 1};  // 5 frames cannot shrink by 6
  EXPECT_FALSE(c.Validate().ok());
  c = DefaultNetworkConfig();
  c.temporal_kernels = {2, 2};
  EXPECT_FALSE(c.Validate().ok());
  c = SmallNetworkConfig();
  c.norm = NormKind::kGroup;
  c.norm_groups = 3;
  EXPECT_FALSE(c.Validate().ok());
  c = SmallNetworkConfig();
  c.min_range_m = 90.0f;
  EXPECT_FALSE(c.Validate().ok());
}

TEST(NetworkConfig, JsonRoundTripAndErrors) {
  NetworkConfig c = SmallNetworkConfig();
  c.norm = NormKind::kInstance;
  c.input_intensity = true;
  c.mean[0] = 12.5f;
  absl::StatusOr<NetworkConfig> back = NetworkConfigFromJson(NetworkConfigToJson(c));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(NetworkConfigToJson(*back), NetworkConfigToJson(c));
  EXPECT_FALSE(NetworkConfigFromJson("{}").ok());
  EXPECT_FALSE(NetworkConfigFromJson("[").ok());
  EXPECT_FALSE(NetworkConfigFromJson(R"({"norm": "layer"})").ok());
}

TEST(NetworkConfig, PriorTravelsInJsonAndAddsAnInputChannel) {
  NetworkConfig c = SmallNetworkConfig();
  c.prior = PriorKind::kRayTracing;
  const std::string json = NetworkConfigToJson(c);
  absl::StatusOr<NetworkConfig> back = NetworkConfigFromJson(json);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->prior, PriorKind::kRayTracing);
  EXPECT_EQ(back->network_inputs(), 2);
  TCNet net(c);
  EXPECT_EQ(net->input_layer->conv->weight.size(1), 2);
  EXPECT_EQ(c.ParameterCount(), SmallNetworkConfig().ParameterCount() + c.channels[0]);
  // Files written before priors existed have none.
  std::string old_file = NetworkConfigToJson(SmallNetworkConfig());
  old_file.replace(old_file.find(R"(,"prior":"none")"), 15, "");
  absl::StatusOr<NetworkConfig> old = NetworkConfigFromJson(old_file);
  ASSERT_TRUE(old.ok()) << old.status();
  EXPECT_EQ(old->prior, PriorKind::kNone);
  std::string bad = json;
  bad.replace(bad.find("ray_tracing"), 11, "oracle");
  EXPECT_FALSE(NetworkConfigFromJson(bad).ok());
}

TEST(TCNet, WithAPriorItCorrectsTheBaseRangeImage) {
  NetworkConfig c = SmallNetworkConfig();
  c.prior = PriorKind::kRayTracing;
  const int64_t h = c.height, w = c.width;
  torch::Tensor logits = torch::zeros({1, 2, 5, h, w});
  logits.select(1, 0).fill_(0.5f);  // +0.5 m everywhere
  torch::Tensor prior = torch::full({1, 5, h, w}, 20.0f);
  prior[0][0][0][0] = -1.0f;   // no prior point: the newest past frame's range is the base
  prior[0][0][0][1] = -1.0f;   // neither: the mean range
  prior[0][0][0][2] = 119.9f;  // clamped to the range interval
  torch::Tensor past = torch::full({1, 1, 5, h, w}, 30.0f);
  past[0][0][4][0][1] = -1.0f;
  const TCNetOutput y = MapOutputs(logits, c, prior, past);
  EXPECT_FLOAT_EQ(y.range[0][1][3][3].item<float>(), 20.5f);
  EXPECT_FLOAT_EQ(y.range[0][0][0][0].item<float>(), 30.5f);
  EXPECT_FLOAT_EQ(y.range[0][0][0][1].item<float>(), c.mean[0] + 0.5f);
  EXPECT_FLOAT_EQ(y.range[0][0][0][2].item<float>(), c.max_range_m);
  EXPECT_FLOAT_EQ(y.mask_logits[0][1][3][3].item<float>(), kPriorMaskLogit);
  EXPECT_FLOAT_EQ(y.mask_logits[0][0][0][0].item<float>(), -kPriorMaskLogit);
}

TEST(TCNet, StateDictNamesAreTheReferences) {
  TCNet net(DefaultNetworkConfig());
  std::map<std::string, std::vector<int64_t>> shapes;
  for (const auto& item : net->named_parameters()) shapes[item.key()] = item.value().sizes().vec();
  for (const auto& item : net->named_buffers()) shapes[item.key()] = item.value().sizes().vec();
  const std::vector<std::pair<std::string, std::vector<int64_t>>> expected = {
      {"input_layer.conv.weight", {16, 1, 1, 1, 1}},
      {"input_layer.conv.bias", {16}},
      {"DownLayers.0.conv0.conv.weight", {16, 16, 3, 3, 3}},
      {"DownLayers.0.norm0.norm.running_var", {16}},
      {"DownLayers.0.conv1.conv.weight", {32, 16, 2, 2, 4}},
      {"DownLayers.4.conv1.conv.weight", {512, 256, 1, 2, 4}},
      {"DownLayers.4.norm1.norm.num_batches_tracked", {}},
      {"UpLayers.0.conv0.weight", {512, 512, 1, 2, 4}},
      {"UpLayers.0.conv1.conv.weight", {256, 512, 3, 3, 3}},
      {"UpLayers.1.conv_skip.conv.weight", {256, 512, 3, 3, 3}},
      {"UpLayers.1.norm_skip.norm.weight", {256}},
      {"UpLayers.4.conv0.weight", {32, 32, 2, 2, 4}},
      {"UpLayers.4.conv1.conv.weight", {16, 32, 3, 3, 3}},
      {"output_layer.conv.weight", {2, 16, 1, 1, 1}},
      {"output_layer.conv.bias", {2}},
      {"mean", {5}},
      {"std", {5}},
  };
  for (const auto& [name, shape] : expected) {
    ASSERT_TRUE(shapes.count(name)) << name;
    EXPECT_EQ(shapes[name], shape) << name;
  }
  EXPECT_FALSE(shapes.count("UpLayers.0.conv_skip.conv.weight"));  // the deepest stage has none
  EXPECT_FALSE(shapes.count("DownLayers.0.conv0.conv.bias"));
}

TEST(TCNet, OutputShapesAndRanges) {
  torch::manual_seed(0);
  for (bool xyz : {false, true}) {
    NetworkConfig c = SmallNetworkConfig();
    c.input_xyz = xyz;
    TCNet net(c);
    net->eval();
    torch::NoGradGuard no_grad;
    const int64_t channels = xyz ? 4 : 1;
    torch::Tensor past = torch::rand({3, channels, c.past_frames, c.height, c.width}) * 50.0;
    past.index_put_({torch::indexing::Slice(), torch::indexing::Slice(), 0, 0}, -1.0);
    const TCNetOutput out = net->forward(past);
    EXPECT_EQ(out.range.sizes(), (std::vector<int64_t>{3, 5, 16, 128}));
    EXPECT_EQ(out.mask_logits.sizes(), out.range.sizes());
    EXPECT_GE(out.range.min().item<float>(), c.min_range_m);
    EXPECT_LE(out.range.max().item<float>(), c.max_range_m);
  }
}

TEST(TCNet, InvalidPixelsEnterAsZeroAfterStandardisation) {
  TCNet net(SmallNetworkConfig());
  torch::Tensor past = torch::full({1, 1, 5, 16, 128}, -1.0);
  past.index_put_({0, 0, 0, 0, 0}, 10.839 + 9.314);
  const torch::Tensor x = net->Standardize(past);
  EXPECT_NEAR(x.index({0, 0, 0, 0, 0}).item<float>(), 1.0, 1e-5);
  EXPECT_EQ(x.abs().sum().item<float>(), x.index({0, 0, 0, 0, 0}).item<float>());
}

TEST(CustomConv3d, CircularPaddingWrapsTheWidthOnly) {
  for (bool circular : {true, false}) {
    CustomConv3d conv(std::make_shared<CustomConv3dImpl>(
        1, 1, std::array<int64_t, 3>{3, 3, 3}, std::array<int64_t, 3>{1, 1, 1},
        std::array<int64_t, 3>{1, 1, 1}, false, circular));
    torch::NoGradGuard no_grad;
    conv->conv->weight.fill_(1.0);
    torch::Tensor x = torch::zeros({1, 1, 3, 4, 16});
    x.index_put_({0, 0, 1, 2, 15}, 1.0);  // a pattern at the right border
    const torch::Tensor y = conv->forward(x);
    ASSERT_EQ(y.sizes(), x.sizes());
    // Across the border: column 0 sees column 15 only when the width wraps.
    EXPECT_EQ(y.index({0, 0, 1, 2, 0}).item<float>(), circular ? 1.0f : 0.0f);
    // Height and time never wrap.
    x.zero_();
    x.index_put_({0, 0, 0, 0, 5}, 1.0);
    const torch::Tensor z = conv->forward(x);
    EXPECT_EQ(z.index({0, 0, 2, 3, 5}).item<float>(), 0.0f);
    EXPECT_EQ(z.index({0, 0, 1, 1, 5}).item<float>(), 1.0f);
  }
}

}  // namespace
}  // namespace lidarcast
