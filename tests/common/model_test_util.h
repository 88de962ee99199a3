// A TCNet with random weights and random batch-norm statistics, so that tests of folding and
// of file round trips see every parameter matter.
#pragma once

#include <torch/torch.h>

#include <array>

#include "lidarcast/model/fusion_selector.h"
#include "lidarcast/network/model_file.h"

namespace lidarcast::testing {

inline void RandomizeNet(TCNet& net, uint64_t seed) {
  torch::manual_seed(seed);
  torch::NoGradGuard no_grad;
  for (auto& item : net->named_parameters()) {
    item.value().copy_(torch::randn_like(item.value()) * 0.2);
  }
  for (auto& item : net->named_buffers()) {
    const std::string& name = item.key();
    if (name.find("running_mean") != std::string::npos)
      item.value().copy_(torch::randn_like(item.value()) * 0.1);
    if (name.find("running_var") != std::string::npos)
      item.value().copy_(torch::rand_like(item.value()) + 0.5);
  }
  net->eval();
}

// The small architecture with the given normalisation and padding, random weights, eval mode.
inline TCNet RandomSmallNet(NormKind norm, bool circular, uint64_t seed) {
  NetworkConfig c = SmallNetworkConfig();
  c.norm = norm;
  c.circular_padding = circular;
  TCNet net(c);
  RandomizeNet(net, seed);
  return net;
}

// Largest difference relative to the largest magnitude of the reference b.
inline double MaxRelative(const torch::Tensor& a, const torch::Tensor& b) {
  return ((a - b).abs().max() / b.abs().max().clamp_min(1e-12)).item<double>();
}

inline ModelMetadata SmallMetadata() {
  ModelMetadata m;
  m.network = SmallNetworkConfig();
  m.sensor = *SensorPreset("hdl64e");
  m.sensor.name = "small";
  m.sensor.height = m.network.height;
  m.sensor.width = m.network.width;
  m.provenance.data = "random weights (test)";
  return m;
}

// The small architecture as a model file would load it: SmallMetadata, random weights, eval mode.
inline LoadedModel RandomSmallModel(uint64_t seed) {
  LoadedModel m;
  m.metadata = SmallMetadata();
  m.net = TCNet(m.metadata.network);
  RandomizeNet(m.net, seed);
  return m;
}

// Ranges in (1, 60) with some invalid pixels, (B, 1, P, H, W).
inline torch::Tensor RandomWindow(int64_t batch, const NetworkConfig& c, uint64_t seed) {
  torch::manual_seed(seed);
  torch::Tensor x = torch::rand({batch, 1, c.past_frames, c.height, c.width}) * 59 + 1;
  return torch::where(torch::rand_like(x) < 0.1, torch::full_like(x, -1.0), x);
}

// A one-layer fusion selector whose logits are `bias` plus `weight` times the sum of the
// (unstandardised) features: with weight 0 it ranks the choices by bias alone.
inline FusionSelector ConstantSelector(std::array<float, kFusionChoices> bias, float weight = 0) {
  FusionSelector s;
  s.mean.assign(kFusionFeatures, 0.0f);
  s.std.assign(kFusionFeatures, 1.0f);
  DenseLayer l;
  l.inputs = kFusionFeatures;
  l.outputs = kFusionChoices;
  l.weight.assign(static_cast<size_t>(l.inputs) * l.outputs, weight);
  l.bias.assign(bias.begin(), bias.end());
  s.layers.push_back(l);
  return s;
}

}  // namespace lidarcast::testing
