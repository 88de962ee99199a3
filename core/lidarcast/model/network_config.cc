#include "lidarcast/model/network_config.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "lidarcast/base/status_macros.h"

namespace lidarcast {
namespace {

// nlohmann's get<int> and get<float> convert out-of-range numbers with undefined behaviour (found
// by tests/fuzz/model_metadata_fuzzer under UBSAN): whole numbers and finite floats in range only.
int CheckedInt(const nlohmann::json& v) {
  if (!v.is_number_integer()) throw std::invalid_argument("an integer field is not a whole number");
  const int64_t wide = v.get<int64_t>();
  if (wide < std::numeric_limits<int>::min() || wide > std::numeric_limits<int>::max()) {
    throw std::invalid_argument("an integer field is out of range");
  }
  return static_cast<int>(wide);
}

std::vector<int> CheckedInts(const nlohmann::json& v) {
  if (!v.is_array()) throw std::invalid_argument("a list of integers is not a list");
  std::vector<int> out;
  for (const nlohmann::json& e : v) out.push_back(CheckedInt(e));
  return out;
}

float CheckedFloat(const nlohmann::json& v) {
  if (!v.is_number()) throw std::invalid_argument("a number field is not a number");
  const double d = v.get<double>();
  if (!std::isfinite(d) || std::abs(d) > std::numeric_limits<float>::max()) {
    throw std::invalid_argument("a number field is out of float range");
  }
  return static_cast<float>(d);
}

std::array<float, 5> CheckedFloats5(const nlohmann::json& v) {
  if (!v.is_array() || v.size() != 5) throw std::invalid_argument("mean and std have 5 numbers");
  std::array<float, 5> out{};
  for (size_t i = 0; i < 5; ++i) out[i] = CheckedFloat(v[i]);
  return out;
}

absl::Status Bad(absl::string_view what) {
  return absl::InvalidArgumentError(absl::StrCat("network config: ", what));
}

int64_t ConvMacs(int64_t out_elements, int64_t in_channels, int64_t kernel_volume) {
  return out_elements * in_channels * kernel_volume;
}

}  // namespace

int NetworkConfig::future_frames() const { return past_frames; }

std::vector<int> NetworkConfig::input_channels() const {
  std::vector<int> c = {kRangeChannel};
  if (input_xyz) c.insert(c.end(), {kXChannel, kYChannel, kZChannel});
  if (input_intensity) c.push_back(kIntensityChannel);
  return c;
}

int NetworkConfig::network_inputs() const {
  return (static_cast<int>(input_channels().size()) + (prior == PriorKind::kNone ? 0 : 1)) *
         column_fold;
}

bool NetworkConfig::has_skip(int stage) const {
  return std::find(skip_channels.begin(), skip_channels.end(), channels[stage + 1]) !=
         skip_channels.end();
}

absl::Status NetworkConfig::Validate() const {
  if (past_frames < 1 || past_frames > 64) return Bad("past_frames must be in [1, 64]");
  if (channels.size() < 2) return Bad("channels needs at least two entries (one stage)");
  for (int c : channels) {
    if (c < 1 || c > 4096) return Bad("every channel count must be in [1, 4096]");
  }
  if (static_cast<int>(temporal_kernels.size()) != stages()) {
    return Bad(absl::StrCat("temporal_kernels has ", temporal_kernels.size(), " entries for ",
                            stages(), " stages"));
  }
  int frames = past_frames;
  for (int k : temporal_kernels) {
    if (k < 1) return Bad("temporal kernels must be at least 1");
    frames -= k - 1;
    if (frames < 1) {
      return Bad(absl::StrCat("temporal kernels (", absl::StrJoin(temporal_kernels, ", "),
                              ") consume more than the ", past_frames, " past frames"));
    }
  }
  if (stride_h < 1 || stride_w < 1) return Bad("strides must be at least 1");
  if (column_fold < 1 || column_fold > 16) return Bad("column_fold must be in [1, 16]");
  int64_t h_div = 1, w_div = column_fold;
  for (int s = 0; s < stages(); ++s) h_div *= stride_h, w_div *= stride_w;
  if (height < 1 || width < 1 || height % h_div != 0 || width % w_div != 0) {
    return Bad(absl::StrCat("height ", height, " and width ", width, " must be multiples of ",
                            h_div, " and ", w_div, " (", stages(), " stages of stride ", stride_h,
                            " x ", stride_w, ", column fold ", column_fold, ")"));
  }
  if (norm == NormKind::kGroup) {
    for (int c : channels) {
      if (norm_groups < 1 || c % norm_groups != 0) {
        return Bad(
            absl::StrCat("group norm: ", norm_groups, " groups do not divide ", c, " channels"));
      }
    }
  }
  for (int i = 0; i < 5; ++i) {
    if (!(std[i] > 0.0f)) return Bad("std values must be positive");
  }
  if (!(max_range_m > min_range_m && min_range_m >= 0.0f)) {
    return Bad("the predicted range interval needs 0 <= min_range_m < max_range_m");
  }
  if (!(mask_threshold > 0.0f && mask_threshold < 1.0f))
    return Bad("mask_threshold must be in (0, 1)");
  return absl::OkStatus();
}

int64_t NetworkConfig::ParameterCount() const {
  auto norm_params = [&](int64_t c) { return norm == NormKind::kNone ? 0 : 2 * c; };
  const int64_t in = network_inputs();
  int64_t n = in * channels[0] + channels[0];
  const int64_t k_spatial = static_cast<int64_t>(stride_h) * stride_w;
  for (int s = 0; s < stages(); ++s) {
    const int64_t ci = channels[s], co = channels[s + 1], t = temporal_kernels[s];
    n += ci * ci * 27 + norm_params(ci) + ci * co * t * k_spatial + norm_params(co);
    // The decoder stage that mirrors it: from co back to ci.
    if (has_skip(s)) n += 2 * co * co * 27 + norm_params(co);
    n += co * co * t * k_spatial + norm_params(co) + co * ci * 27 + norm_params(ci);
  }
  return n + channels[0] * network_outputs() + network_outputs();
}

int64_t NetworkConfig::Macs() const {
  const int64_t k_spatial = static_cast<int64_t>(stride_h) * stride_w;
  int64_t t = past_frames, h = height, w = network_width();
  int64_t macs = ConvMacs(t * h * w * channels[0], network_inputs(), 1);
  std::vector<std::array<int64_t, 3>> sizes;  // (t, h, w) at the input of each stage
  for (int s = 0; s < stages(); ++s) {
    const int64_t ci = channels[s], co = channels[s + 1];
    sizes.push_back({t, h, w});
    macs += ConvMacs(t * h * w * ci, ci, 27);
    t -= temporal_kernels[s] - 1, h /= stride_h, w /= stride_w;
    macs += ConvMacs(t * h * w * co, ci, temporal_kernels[s] * k_spatial);
  }
  for (int s = stages() - 1; s >= 0; --s) {
    const int64_t ci = channels[s + 1], co = channels[s];
    if (has_skip(s)) macs += ConvMacs(t * h * w * ci, 2 * ci, 27);
    // The transposed convolution: every input element meets every kernel tap once.
    macs += ConvMacs(t * h * w * ci, ci, temporal_kernels[s] * k_spatial);
    t = sizes[s][0], h = sizes[s][1], w = sizes[s][2];
    macs += ConvMacs(t * h * w * co, ci, 27);
  }
  return macs + ConvMacs(t * h * w * network_outputs(), channels[0], 1);
}

absl::string_view NormKindName(NormKind kind) {
  switch (kind) {
    case NormKind::kBatch:
      return "batch";
    case NormKind::kGroup:
      return "group";
    case NormKind::kInstance:
      return "instance";
    case NormKind::kNone:
      return "none";
  }
  return "batch";
}

absl::StatusOr<NormKind> ParseNormKind(absl::string_view name) {
  for (NormKind k : {NormKind::kBatch, NormKind::kGroup, NormKind::kInstance, NormKind::kNone}) {
    if (NormKindName(k) == name) return k;
  }
  return Bad(absl::StrCat("normalisation '", name, "' is not batch, group, instance or none"));
}

absl::string_view PriorKindName(PriorKind kind) {
  switch (kind) {
    case PriorKind::kRayTracing:
      return "ray_tracing";
    case PriorKind::kFusion:
      return "fusion";
    case PriorKind::kNone:
      break;
  }
  return "none";
}

absl::StatusOr<PriorKind> ParsePriorKind(absl::string_view name) {
  for (PriorKind k : {PriorKind::kNone, PriorKind::kRayTracing, PriorKind::kFusion}) {
    if (PriorKindName(k) == name) return k;
  }
  return Bad(absl::StrCat("prior '", name, "' is not none, ray_tracing or fusion"));
}

std::string NetworkConfigToJson(const NetworkConfig& c) {
  nlohmann::json j = {{"past_frames", c.past_frames},
                      {"height", c.height},
                      {"width", c.width},
                      {"channels", c.channels},
                      {"skip_channels", c.skip_channels},
                      {"temporal_kernels", c.temporal_kernels},
                      {"stride_h", c.stride_h},
                      {"stride_w", c.stride_w},
                      {"circular_padding", c.circular_padding},
                      {"norm", std::string(NormKindName(c.norm))},
                      {"norm_groups", c.norm_groups},
                      {"input_xyz", c.input_xyz},
                      {"input_intensity", c.input_intensity},
                      {"mean", c.mean},
                      {"std", c.std},
                      {"min_range_m", c.min_range_m},
                      {"max_range_m", c.max_range_m},
                      {"mask_threshold", c.mask_threshold},
                      {"prior", std::string(PriorKindName(c.prior))},
                      {"column_fold", c.column_fold}};
  return j.dump();
}

absl::StatusOr<NetworkConfig> NetworkConfigFromJson(absl::string_view json_text) {
  const nlohmann::json j = nlohmann::json::parse(std::string(json_text), nullptr, false);
  if (j.is_discarded() || !j.is_object()) return Bad("not a JSON object");
  NetworkConfig c;
  try {
    // Every field must be there: a model file states its architecture completely.
    c.past_frames = CheckedInt(j.at("past_frames"));
    c.height = CheckedInt(j.at("height"));
    c.width = CheckedInt(j.at("width"));
    c.channels = CheckedInts(j.at("channels"));
    c.skip_channels = CheckedInts(j.at("skip_channels"));
    c.temporal_kernels = CheckedInts(j.at("temporal_kernels"));
    c.stride_h = CheckedInt(j.at("stride_h"));
    c.stride_w = CheckedInt(j.at("stride_w"));
    c.circular_padding = j.at("circular_padding").get<bool>();
    absl::StatusOr<NormKind> norm = ParseNormKind(j.at("norm").get<std::string>());
    if (!norm.ok()) return norm.status();
    c.norm = *norm;
    c.norm_groups = CheckedInt(j.at("norm_groups"));
    c.input_xyz = j.at("input_xyz").get<bool>();
    c.input_intensity = j.at("input_intensity").get<bool>();
    c.mean = CheckedFloats5(j.at("mean"));
    c.std = CheckedFloats5(j.at("std"));
    c.min_range_m = CheckedFloat(j.at("min_range_m"));
    c.max_range_m = CheckedFloat(j.at("max_range_m"));
    c.mask_threshold = CheckedFloat(j.at("mask_threshold"));
    // Optional: model files written before priors existed have none.
    if (j.contains("prior")) {
      absl::StatusOr<PriorKind> prior = ParsePriorKind(j.at("prior").get<std::string>());
      if (!prior.ok()) return prior.status();
      c.prior = *prior;
    }
    // Optional: model files written before folding existed run at their full width.
    if (j.contains("column_fold")) c.column_fold = CheckedInt(j.at("column_fold"));
  } catch (const nlohmann::json::exception& e) {
    return Bad(e.what());
  } catch (const std::invalid_argument& e) {
    return Bad(e.what());
  }
  LIDARCAST_RETURN_IF_ERROR(c.Validate());
  return c;
}

NetworkConfig DefaultNetworkConfig() { return NetworkConfig(); }

NetworkConfig SmallNetworkConfig() {
  NetworkConfig c;
  c.height = 16;
  c.width = 128;
  c.channels = {8, 16, 32};
  c.skip_channels = {16};
  c.temporal_kernels = {2, 2};
  c.norm_groups = 4;
  return c;
}

}  // namespace lidarcast
