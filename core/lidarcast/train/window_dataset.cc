#include "lidarcast/train/window_dataset.h"

#include <algorithm>
#include <atomic>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/parallel_for.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/geometry/point_kd_tree.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/predict/baselines.h"
#include "lidarcast/predict/engine_predictor.h"

namespace lidarcast {

absl::StatusOr<WindowDataset> WindowDataset::Load(const std::filesystem::path& root,
                                                  const std::vector<std::string>& sequences,
                                                  const SensorConfig& sensor, int past, int future,
                                                  const std::function<void(int, int)>& progress,
                                                  PriorKind prior, bool prior_distances) {
  if (sequences.empty()) return absl::InvalidArgumentError("no sequences named");
  LIDARCAST_ASSIGN_OR_RETURN(std::vector<NamedDrive> named, OpenDrives(root, sequences));
  std::vector<RecordedDrive> drives;
  for (NamedDrive& d : named) drives.push_back(std::move(d.drive));
  return Load(drives, sensor, past, future, progress, prior, prior_distances);
}

absl::StatusOr<WindowDataset> WindowDataset::Load(const std::vector<RecordedDrive>& seqs,
                                                  const SensorConfig& sensor, int past, int future,
                                                  const std::function<void(int, int)>& progress,
                                                  PriorKind prior, bool prior_distances) {
  LIDARCAST_ASSIGN_OR_RETURN(RangeProjector projector, RangeProjector::Create(sensor));
  if (past < 1 || future < 1) return absl::InvalidArgumentError("past and future must be >= 1");
  int total = 0;
  for (const RecordedDrive& d : seqs) total += d.num_frames();
  WindowDataset data;
  data.past_ = past;
  data.future_ = future;
  int done = 0;
  RangeImage image;
  ProjectionOptions options;
  options.with_attributes = false;
  for (size_t q = 0; q < seqs.size(); ++q) {
    const int n = seqs[q].num_frames();
    torch::Tensor frames = torch::empty({n, sensor.height, sensor.width}, torch::kHalf);
    for (int f = 0; f < n; ++f) {
      LIDARCAST_ASSIGN_OR_RETURN(PointCloud cloud, seqs[q].Scan(f));
      projector.ProjectInto(cloud, &image, options);
      frames[f].copy_(
          torch::from_blob(image.range.data(), {sensor.height, sensor.width}, torch::kFloat));
      if (progress) progress(++done, total);
    }
    for (int64_t t = 0; t + past + future <= n; ++t)
      data.index_.emplace_back(static_cast<int>(q), t);
    data.frames_.push_back(frames);
  }
  if (data.index_.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("no drive has the ", past + future, " frames one window needs"));
  }
  if (prior == PriorKind::kFusion) {
    return absl::UnimplementedError(
        "a network on a fusion prior is not trained by lidarcast-train; lidarcast-train-fusion "
        "trains the selector");
  }
  if (prior != PriorKind::kNone) {
    if (absl::Status s = data.ComputePriors(sensor, seqs, progress, prior_distances); !s.ok())
      return s;
  }
  return data;
}

absl::Status WindowDataset::ComputePriors(const SensorConfig& sensor,
                                          const std::vector<RecordedDrive>& seqs,
                                          const std::function<void(int, int)>& progress,
                                          bool distances) {
  LIDARCAST_ASSIGN_OR_RETURN(RangeProjector projector, RangeProjector::Create(sensor));
  const BaselinePredictor ray_tracing(BaselineKind::kRayTracing, projector, future_);
  std::vector<std::vector<Pose>> poses;
  poses.reserve(seqs.size());
  for (const RecordedDrive& d : seqs) poses.push_back(d.poses());
  const int64_t pixels = static_cast<int64_t>(sensor.height) * sensor.width;
  priors_ = torch::empty({size(), future_, sensor.height, sensor.width}, torch::kHalf);
  if (distances) {
    prior_distances_ = torch::zeros({size(), future_, sensor.height, sensor.width}, torch::kHalf);
  }
  std::atomic<int> done{0};
  std::vector<absl::Status> status(internal::ResolveThreads(0));
  internal::ParallelFor(size(), 0, 16, [&](int64_t begin, int64_t end, int block) {
    for (int64_t i = begin; i < end && status[block].ok(); ++i) {
      const auto [q, t] = index_[i];
      const torch::Tensor past = frames_[q].narrow(0, t, past_).to(torch::kFloat).contiguous();
      PredictorInput in;
      for (int p = 0; p < past_; ++p) {
        const float* r = past[p].data_ptr<float>();
        in.past_ranges.emplace_back(r, r + pixels);
      }
      if (static_cast<int64_t>(poses[q].size()) >= t + past_)
        in.past_poses.assign(poses[q].begin() + t, poses[q].begin() + t + past_);
      absl::StatusOr<PredictorOutput> out = PredictPrior(ray_tracing, in);
      if (!out.ok()) {
        status[block] = out.status();
        break;
      }
      for (int f = 0; f < future_; ++f) {
        priors_[i][f].copy_(
            torch::from_blob(out->ranges[f].data(), {sensor.height, sensor.width}, torch::kFloat));
        if (!distances) continue;
        const torch::Tensor truth_image = frames_[q][t + past_ + f].to(torch::kFloat).contiguous();
        const float* truth_range = truth_image.data_ptr<float>();
        std::vector<float> weight =
            PixelChamferWeights(projector, out->ranges[f],
                                absl::MakeConstSpan(truth_range, static_cast<size_t>(pixels)));
        prior_distances_[i][f].copy_(
            torch::from_blob(weight.data(), {sensor.height, sensor.width}, torch::kFloat));
      }
      if (progress && block == 0) progress(done.load(), static_cast<int>(size()));
      ++done;
    }
  });
  for (const absl::Status& s : status) {
    if (!s.ok()) return s;
  }
  return absl::OkStatus();
}

WindowSample WindowDataset::Get(int64_t i) const {
  const auto [q, t] = index_[i];
  const torch::Tensor w = frames_[q].narrow(0, t, past_ + future_).to(torch::kFloat);
  return {w.narrow(0, 0, past_), w.narrow(0, past_, future_)};
}

WindowBatch WindowDataset::Batch(const std::vector<int64_t>& indices) const {
  std::vector<torch::Tensor> past, future, prior;
  for (int64_t i : indices) {
    WindowSample s = Get(i);
    past.push_back(s.past);
    future.push_back(s.future);
    if (priors_.defined()) prior.push_back(priors_[i].to(torch::kFloat));
  }
  WindowBatch b{torch::stack(past), torch::stack(future), {}, {}};
  if (!prior.empty()) b.prior = torch::stack(prior);
  if (prior_distances_.defined()) {
    std::vector<torch::Tensor> d;
    d.reserve(indices.size());
    for (int64_t i : indices) d.push_back(prior_distances_[i].to(torch::kFloat));
    b.prior_distance = torch::stack(d);
  }
  return b;
}

WindowBatch MirroredBatch(const WindowBatch& batch) {
  WindowBatch out;
  out.past = batch.past.flip({-1});
  out.future = batch.future.flip({-1});
  if (batch.prior.defined()) out.prior = batch.prior.flip({-1});
  if (batch.prior_distance.defined()) out.prior_distance = batch.prior_distance.flip({-1});
  return out;
}

std::vector<float> PixelChamferWeights(const RangeProjector& projector,
                                       absl::Span<const float> prior,
                                       absl::Span<const float> truth) {
  std::vector<float> weight(prior.size(), 0.0f);
  std::vector<int32_t> prior_pixels, truth_pixels;
  const PointCloud p = projector.Reproject(prior, {}, {}, &prior_pixels);
  const PointCloud g = projector.Reproject(truth, {}, {}, &truth_pixels);
  if (p.points.empty() || g.points.empty()) return weight;
  const PointKdTree to_truth(g.points), to_prior(p.points);
  for (size_t k = 0; k < p.points.size(); ++k) {
    weight[prior_pixels[k]] = static_cast<float>(
        std::min<double>(kMaxPriorDistance, to_truth.Nearest(p.points[k]).squared_distance));
  }
  for (size_t k = 0; k < g.points.size(); ++k) {
    if (prior[truth_pixels[k]] > 0) continue;
    weight[truth_pixels[k]] = static_cast<float>(
        std::min<double>(kMaxPriorDistance, to_prior.Nearest(g.points[k]).squared_distance));
  }
  return weight;
}

}  // namespace lidarcast
