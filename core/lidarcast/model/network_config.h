// The architecture of TCNet, the paper's spatio-temporal encoder-decoder, as plain data: it
// travels in model files and is validated before any tensor exists.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace lidarcast {

enum class NormKind { kBatch, kGroup, kInstance, kNone };

// A baseline prediction the network refines instead of predicting from scratch. With a prior the
// network sees the prior's F range images as one more input channel (frame f beside past frame f)
// and its outputs are corrections of a base range image: range = base + kPriorRangeScaleM * c0,
// clamped to the range interval, where base is the prior where it has a point, else the newest
// past frame, else the mean range; mask logit = c1 + kPriorMaskLogit where the prior has a point,
// c1 - kPriorMaskLogit where not. With c0 = c1 = 0 the output is the prior itself.
// kFusion: the prior is the per-pixel choice of a learned selector among the baselines' candidates
// (ModelMetadata::fusion, fusion_selector.h).
enum class PriorKind { kNone, kRayTracing, kFusion };

inline constexpr float kPriorRangeScaleM = 1.0f;
inline constexpr float kPriorMaskLogit = 4.0f;

// Indices into NetworkConfig::mean / std, as in the reference (range, x, y, z, intensity).
enum InputChannel {
  kRangeChannel = 0,
  kXChannel = 1,
  kYChannel = 2,
  kZChannel = 3,
  kIntensityChannel = 4
};

struct NetworkConfig {
  int past_frames = 5;  // P
  int height = 64;
  int width = 2048;
  std::vector<int> channels = {16, 32, 64, 128, 256, 512};
  std::vector<int> skip_channels = {32, 64, 128, 256};  // encoder outputs carried to the decoder
  std::vector<int> temporal_kernels = {2, 2, 2, 2, 1};  // one per down stage
  int stride_h = 2;                                     // spatial down-sampling per stage
  int stride_w = 4;
  bool circular_padding = true;
  NormKind norm = NormKind::kBatch;
  int norm_groups = 8;  // for NormKind::kGroup
  bool input_xyz = false;
  bool input_intensity = false;
  // Input standardisation per channel (range, x, y, z, intensity), from the training split.
  std::array<float, 5> mean = {10.839f, 0.0f, 0.0f, 0.0f, 0.0f};
  std::array<float, 5> std = {9.314f, 1.0f, 1.0f, 1.0f, 1.0f};
  // The range output is min + sigmoid(c0) * (max - min).
  float min_range_m = 1.0f;
  float max_range_m = 85.0f;
  float mask_threshold = 0.5f;
  PriorKind prior = PriorKind::kNone;
  // Space-to-depth along the width: the network runs at width / column_fold columns and sees
  // column_fold neighbouring columns as channels of one pixel (channel c * fold + phase); its
  // output layer gives 2 * column_fold channels that unfold back to the full width. A model that
  // answers at a sensor's full resolution for the cost of a narrower network.
  int column_fold = 1;
  // Columns the network's layers see: width / column_fold.
  int network_width() const { return width / column_fold; }

  int stages() const { return static_cast<int>(channels.size()) - 1; }
  // Frames the decoder produces: the mirrored temporal kernels give back P.
  int future_frames() const;
  // Input channels in order: range, then x, y, z when input_xyz, then intensity.
  std::vector<int> input_channels() const;
  // Channels of the first layer: the input channels, plus one for the prior when there is one,
  // times column_fold.
  int network_inputs() const;
  // Channels of the output layer: range and mask, times column_fold.
  int network_outputs() const { return 2 * column_fold; }
  bool has_skip(int stage) const;  // whether encoder stage `stage` feeds the decoder

  absl::Status Validate() const;
  int64_t ParameterCount() const;
  // Multiply-accumulates of one forward pass at batch 1.
  int64_t Macs() const;
};

absl::string_view NormKindName(NormKind kind);
absl::StatusOr<NormKind> ParseNormKind(absl::string_view name);
absl::string_view PriorKindName(PriorKind kind);
absl::StatusOr<PriorKind> ParsePriorKind(absl::string_view name);

std::string NetworkConfigToJson(const NetworkConfig& config);
absl::StatusOr<NetworkConfig> NetworkConfigFromJson(absl::string_view json_text);

// The reference's default (64 x 2048, 17,012,802 parameters) and a small configuration for tests
// and quick runs (16 x 128, two stages).
NetworkConfig DefaultNetworkConfig();
NetworkConfig SmallNetworkConfig();

}  // namespace lidarcast
