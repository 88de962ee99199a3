#include "lidarcast/train/precision_comparison.h"

#include <torch/torch.h>

#include <algorithm>
#include <memory>

#include "lidarcast/base/status_macros.h"
#include "lidarcast/geometry/chamfer.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/predict/engine.h"

namespace lidarcast {

absl::StatusOr<PrecisionComparison> ComparePrecisions(
    const std::filesystem::path& model_path, const WindowDataset& data,
    const std::vector<std::string>& precisions, int64_t windows, const std::string& device,
    const std::function<void(int64_t)>& progress) {
  if (precisions.empty()) return absl::InvalidArgumentError("no precision to compare");
  if (data.size() == 0) return absl::InvalidArgumentError("the dataset has no window");
  PrecisionComparison out;
  std::vector<std::unique_ptr<Engine>> engines;
  for (const std::string& p : precisions) {
    EngineOptions o;
    o.device = device;
    o.precision = p;
    LIDARCAST_ASSIGN_OR_RETURN(std::unique_ptr<Engine> e, Engine::Load(model_path, o));
    out.precisions.push_back(e->precision());
    engines.push_back(std::move(e));
  }
  const ModelMetadata& meta = engines.front()->metadata();
  LIDARCAST_ASSIGN_OR_RETURN(RangeProjector projector, RangeProjector::Create(meta.sensor));
  const int64_t n = std::min<int64_t>(data.size(), std::max<int64_t>(1, windows));
  const int frames = meta.network.future_frames();
  const int64_t pixels = static_cast<int64_t>(meta.network.height) * meta.network.width;
  std::vector<std::vector<double>> sums(engines.size(), std::vector<double>(frames, 0.0));
  out.windows_per_step.assign(frames, 0);
  ReprojectionOptions ro;
  ro.mask_threshold = meta.network.mask_threshold;
  for (int64_t k = 0; k < n; ++k) {
    const WindowBatch window = data.Batch({k * data.size() / n});
    std::vector<EnginePrediction> preds;
    for (const auto& e : engines) {
      LIDARCAST_ASSIGN_OR_RETURN(EnginePrediction p, e->Predict(window.past, {}, window.prior));
      preds.push_back(std::move(p));
    }
    for (int f = 0; f < frames; ++f) {
      const torch::Tensor gt = window.future[0][f].contiguous();
      const PointCloud truth =
          projector.Reproject(absl::MakeConstSpan(gt.data_ptr<float>(), pixels));
      std::vector<double> d;
      for (const EnginePrediction& p : preds) {
        const torch::Tensor r = p.range[0][f].cpu().contiguous();
        const torch::Tensor m = p.mask_prob[0][f].cpu().contiguous();
        const PointCloud cloud =
            projector.Reproject(absl::MakeConstSpan(r.data_ptr<float>(), pixels),
                                absl::MakeConstSpan(m.data_ptr<float>(), pixels), ro);
        absl::StatusOr<ChamferResult> c = ChamferDistance(cloud.points, truth.points);
        if (!c.ok()) break;
        d.push_back(c->distance);
      }
      if (d.size() != preds.size()) continue;  // an empty cloud: the step is skipped for all
      for (size_t e = 0; e < d.size(); ++e) sums[e][f] += d[e];
      ++out.windows_per_step[f];
    }
    if (progress) progress(k + 1);
  }
  out.windows = n;
  for (const auto& s : sums) {
    std::vector<double> means(frames, 0.0);
    for (int f = 0; f < frames; ++f) {
      if (out.windows_per_step[f] > 0) means[f] = s[f] / out.windows_per_step[f];
    }
    out.chamfer.push_back(std::move(means));
  }
  return out;
}

}  // namespace lidarcast
