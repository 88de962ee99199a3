#include "lidarcast/predict/fused_predictor.h"

#include <Eigen/Core>
#include <algorithm>
#include <limits>

#include "lidarcast/base/parallel_for.h"
#include "lidarcast/base/status_macros.h"

namespace lidarcast {
namespace {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

constexpr int64_t kRowsPerBlock = 4096;

// Whether candidate `choice` exists for a pixel, from its features (has cv, has rt, has newest).
bool Available(const float* f, int choice) { return choice == kChooseNothing || f[choice] > 0; }

}  // namespace

std::vector<uint8_t> SelectFusionChoices(const FusionSelector& selector,
                                         const std::vector<float>& features) {
  const int64_t pixels = static_cast<int64_t>(features.size()) / kFusionFeatures;
  std::vector<uint8_t> choices(pixels, kChooseNothing);
  std::vector<int64_t> rows;  // pixels with at least one candidate
  rows.reserve(pixels);
  for (int64_t i = 0; i < pixels; ++i) {
    const float* f = features.data() + i * kFusionFeatures;
    if (f[0] > 0 || f[1] > 0 || f[2] > 0) rows.push_back(i);
  }
  const Eigen::Map<const Eigen::RowVectorXf> mean(selector.mean.data(), kFusionFeatures);
  const Eigen::RowVectorXf inv_std =
      Eigen::Map<const Eigen::RowVectorXf>(selector.std.data(), kFusionFeatures).cwiseInverse();
  const int64_t n = static_cast<int64_t>(rows.size());
  for (int64_t begin = 0; begin < n; begin += kRowsPerBlock) {
    const int64_t count = std::min(kRowsPerBlock, n - begin);
    RowMatrix x(count, kFusionFeatures);
    for (int64_t r = 0; r < count; ++r) {
      x.row(r) = Eigen::Map<const Eigen::RowVectorXf>(
          features.data() + rows[begin + r] * kFusionFeatures, kFusionFeatures);
    }
    x = ((x.rowwise() - mean).array().rowwise() * inv_std.array()).matrix();
    for (size_t l = 0; l < selector.layers.size(); ++l) {
      const DenseLayer& layer = selector.layers[l];
      const Eigen::Map<const RowMatrix> weight(layer.weight.data(), layer.outputs, layer.inputs);
      const Eigen::Map<const Eigen::RowVectorXf> bias(layer.bias.data(), layer.outputs);
      RowMatrix y = x * weight.transpose();
      y.rowwise() += bias;
      if (l + 1 < selector.layers.size()) y = y.cwiseMax(0.0f);
      x = std::move(y);
    }
    for (int64_t r = 0; r < count; ++r) {
      const int64_t i = rows[begin + r];
      const float* f = features.data() + i * kFusionFeatures;
      int best = kChooseNothing;
      float best_logit = -std::numeric_limits<float>::infinity();
      for (int c = 0; c < kFusionChoices; ++c) {
        if (Available(f, c) && x(r, c) > best_logit) best_logit = x(r, c), best = c;
      }
      choices[i] = static_cast<uint8_t>(best);
    }
  }
  return choices;
}

std::vector<float> ApplyFusionChoices(const WindowCandidates& c, int step,
                                      const std::vector<uint8_t>& choices) {
  const StepCandidates& s = c.steps[step];
  std::vector<float> out(choices.size(), -1.0f);
  for (size_t i = 0; i < choices.size(); ++i) {
    switch (choices[i]) {
      case kChooseConstantVelocity:
        out[i] = s.constant_velocity[i];
        break;
      case kChooseRayTracing:
        out[i] = s.ray_tracing[i];
        break;
      case kChooseNewest:
        out[i] = (*c.newest)[i];
        break;
      default:
        break;
    }
  }
  return out;
}

FusedPredictor::FusedPredictor(FusionSelector selector, const RangeProjector& projector,
                               int future_frames, IcpOptions icp)
    : selector_(std::move(selector)), projector_(projector), future_(future_frames), icp_(icp) {}

absl::StatusOr<PredictorOutput> FusedPredictor::Predict(const PredictorInput& input) const {
  LIDARCAST_ASSIGN_OR_RETURN(const WindowCandidates candidates,
                             RenderFusionCandidates(input, projector_, future_, icp_));
  PredictorOutput out;
  out.ranges.resize(future_);
  out.mask_prob.resize(future_);
  internal::ParallelFor(future_, 0, 1, [&](int64_t begin, int64_t end, int) {
    std::vector<float> features;
    for (int64_t k = begin; k < end; ++k) {
      FusionFeatures(candidates, static_cast<int>(k), projector_, &features);
      out.ranges[k] =
          ApplyFusionChoices(candidates, static_cast<int>(k), SelectFusionChoices(selector_, features));
      out.mask_prob[k].resize(out.ranges[k].size());
      for (size_t i = 0; i < out.ranges[k].size(); ++i) {
        out.mask_prob[k][i] = out.ranges[k][i] > 0 ? 1.0f : 0.0f;
      }
    }
  });
  return out;
}

}  // namespace lidarcast
