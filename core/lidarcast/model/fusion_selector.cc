#include "lidarcast/model/fusion_selector.h"

#include <cmath>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"

namespace lidarcast {
namespace {

absl::Status Bad(absl::string_view what) {
  return absl::InvalidArgumentError(absl::StrCat("fusion selector: ", what));
}

bool AllFinite(const std::vector<float>& v) {
  for (float x : v) {
    if (!std::isfinite(x)) return false;
  }
  return true;
}

}  // namespace

absl::Status FusionSelector::Validate() const {
  if (mean.size() != kFusionFeatures || std.size() != kFusionFeatures) {
    return Bad(absl::StrCat("mean and std need ", kFusionFeatures, " values each"));
  }
  for (float s : std) {
    if (!(s > 0) || !std::isfinite(s)) return Bad("std values must be positive");
  }
  if (!AllFinite(mean)) return Bad("mean values must be finite");
  if (layers.empty() || layers.size() > 8) return Bad("needs 1 to 8 layers");
  int inputs = kFusionFeatures;
  for (size_t i = 0; i < layers.size(); ++i) {
    const DenseLayer& l = layers[i];
    if (l.inputs != inputs) {
      return Bad(
          absl::StrCat("layer ", i, " takes ", l.inputs, " inputs, the previous gives ", inputs));
    }
    if (l.outputs < 1 || l.outputs > 1024)
      return Bad(absl::StrCat("layer ", i, ": 1-1024 outputs"));
    if (l.weight.size() != static_cast<size_t>(l.inputs) * l.outputs ||
        l.bias.size() != static_cast<size_t>(l.outputs)) {
      return Bad(absl::StrCat("layer ", i, ": weight or bias of the wrong size"));
    }
    if (!AllFinite(l.weight) || !AllFinite(l.bias)) {
      return Bad(absl::StrCat("layer ", i, ": values must be finite"));
    }
    inputs = l.outputs;
  }
  if (inputs != kFusionChoices)
    return Bad(absl::StrCat("the last layer must give ", kFusionChoices));
  if (!(empty_cost_m2 > 0) || !std::isfinite(empty_cost_m2))
    return Bad("empty_cost_m2 must be > 0");
  if (constant_velocity_steps < 0 || constant_velocity_steps > kMaxConstantVelocitySteps) {
    return Bad(
        absl::StrCat("constant_velocity_steps must lie in [0, ", kMaxConstantVelocitySteps, "]"));
  }
  if (!(constant_velocity_below_m >= 0.0f &&
        constant_velocity_below_m <= kMaxConstantVelocityBelowM))
    return Bad(absl::StrCat("constant_velocity_below_m must lie in [0, ",
                            kMaxConstantVelocityBelowM, "]"));
  if (!(newest_within_m >= 0.0f && newest_within_m <= kMaxNewestWithinM))
    return Bad(absl::StrCat("newest_within_m must lie in [0, ", kMaxNewestWithinM, "]"));
  return absl::OkStatus();
}

int64_t FusionSelector::ParameterCount() const {
  int64_t n = 0;
  for (const DenseLayer& l : layers) n += static_cast<int64_t>(l.weight.size() + l.bias.size());
  return n;
}

std::string FusionSelectorToJson(const FusionSelector& s) {
  nlohmann::json layers = nlohmann::json::array();
  for (const DenseLayer& l : s.layers) {
    layers.push_back(
        {{"inputs", l.inputs}, {"outputs", l.outputs}, {"weight", l.weight}, {"bias", l.bias}});
  }
  nlohmann::json j = {{"features", kFusionFeatures},
                      {"mean", s.mean},
                      {"std", s.std},
                      {"layers", layers},
                      {"empty_cost_m2", s.empty_cost_m2},
                      {"constant_velocity_steps", s.constant_velocity_steps},
                      {"constant_velocity_below_m", s.constant_velocity_below_m}};
  // Written only where set, so that a selector without it keeps its file byte for byte.
  if (s.newest_within_m > 0) j["newest_within_m"] = s.newest_within_m;
  return j.dump();
}

absl::StatusOr<FusionSelector> FusionSelectorFromJson(absl::string_view text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return Bad("not a JSON object");
  FusionSelector s;
  try {
    if (j.value("features", 0) != kFusionFeatures) {
      return Bad(absl::StrCat("features must be ", kFusionFeatures));
    }
    s.mean = j.at("mean").get<std::vector<float>>();
    s.std = j.at("std").get<std::vector<float>>();
    s.empty_cost_m2 = j.value("empty_cost_m2", 1.0f);
    s.constant_velocity_steps = j.value("constant_velocity_steps", 0);
    s.constant_velocity_below_m = j.value("constant_velocity_below_m", 0.0f);
    s.newest_within_m = j.value("newest_within_m", 0.0f);
    for (const nlohmann::json& l : j.at("layers")) {
      DenseLayer d;
      d.inputs = l.at("inputs").get<int>();
      d.outputs = l.at("outputs").get<int>();
      d.weight = l.at("weight").get<std::vector<float>>();
      d.bias = l.at("bias").get<std::vector<float>>();
      s.layers.push_back(std::move(d));
    }
  } catch (const nlohmann::json::exception& e) {
    return Bad(e.what());
  }
  if (absl::Status v = s.Validate(); !v.ok()) return v;
  return s;
}

}  // namespace lidarcast
