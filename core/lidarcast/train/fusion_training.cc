#include "lidarcast/train/fusion_training.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/parallel_for.h"
#include "lidarcast/base/random.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/geometry/chamfer.h"
#include "lidarcast/geometry/ego_motion.h"
#include "lidarcast/geometry/point_kd_tree.h"
#include "lidarcast/geometry/scan_odometry.h"
#include "lidarcast/io/kitti_sequence.h"
#include "lidarcast/predict/fused_predictor.h"
#include "lidarcast/predict/fusion_candidates.h"

namespace lidarcast {
namespace {

// First frames of the windows to use: all, or `max` spread evenly.
std::vector<int> WindowStarts(int frames, int span, int max) {
  std::vector<int> all;
  for (int t = 0; t + span <= frames; ++t) all.push_back(t);
  if (max <= 0 || static_cast<int>(all.size()) <= max) return all;
  std::vector<int> out;
  for (int i = 0; i < max; ++i) out.push_back(all[static_cast<size_t>(i) * all.size() / max]);
  return out;
}

PredictorInput WindowInput(const FusionDrive& drive, int t, int past, bool with_poses) {
  PredictorInput in;
  in.past_ranges.assign(drive.ranges.begin() + t, drive.ranges.begin() + t + past);
  const std::vector<Pose>& poses = with_poses ? drive.poses : drive.odometry_poses;
  if (!poses.empty()) in.past_poses.assign(poses.begin() + t, poses.begin() + t + past);
  return in;
}

// One predicted frame of one window, as the examples see it.
struct ExampleStep {
  const std::vector<float>& features;  // every pixel's, row-major
  const StepCandidates& candidates;
  const std::vector<float>& newest;
  const PointKdTree& truth;
  const std::vector<Eigen::Vector3f>& dirs;
};

// Appends `pixels` of `pixel_ids` (a partial shuffle with rng) to out: their features, each
// candidate's capped squared distance to the truth (-1 where absent) and the empty pixel's cost.
void SamplePixels(const ExampleStep& step, std::vector<int64_t> pixel_ids, int64_t pixels,
                  sim::Rng* rng, const FusionExampleOptions& o, FusionExamples* out) {
  const int64_t take = std::min<int64_t>(pixels, pixel_ids.size());
  for (int64_t i = 0; i < take; ++i) {  // partial Fisher-Yates
    const int64_t j = i + static_cast<int64_t>(rng->Next() % (pixel_ids.size() - i));
    std::swap(pixel_ids[i], pixel_ids[j]);
  }
  const StepCandidates& s = step.candidates;
  const int64_t first_row = out->rows;
  double best_sum = 0;
  for (int64_t n = 0; n < take; ++n) {
    const int64_t i = pixel_ids[n];
    out->features.insert(out->features.end(), step.features.begin() + i * kFusionFeatures,
                         step.features.begin() + (i + 1) * kFusionFeatures);
    double best = o.max_distance_m * o.max_distance_m;
    for (float r : {s.constant_velocity[i], s.ray_tracing[i], step.newest[i]}) {
      if (r <= 0) {
        out->costs.push_back(-1.0f);
        continue;
      }
      const double d = std::min<double>(
          o.max_distance_m, std::sqrt(step.truth.Nearest(step.dirs[i] * r).squared_distance));
      out->costs.push_back(static_cast<float>(d * d));
      best = std::min(best, d * d);
    }
    out->costs.push_back(0.0f);  // the empty pixel's, below
    best_sum += best;
    ++out->rows;
  }
  const float empty = static_cast<float>(o.empty_cost_m2 + o.empty_cost_relative * best_sum /
                                                               std::max<int64_t>(1, take));
  for (int64_t row = first_row; row < out->rows; ++row) {
    out->costs[row * kFusionChoices + kChooseNothing] = empty;
  }
}

}  // namespace

absl::StatusOr<FusionDrive> LoadFusionDrive(const std::string& name, const RecordedDrive& recorded,
                                            const RangeProjector& projector) {
  FusionDrive drive;
  drive.name = name;
  drive.ranges.resize(recorded.num_frames());
  std::vector<absl::Status> errors(recorded.num_frames());
  internal::ParallelFor(recorded.num_frames(), 0, 1, [&](int64_t begin, int64_t end, int) {
    for (int64_t f = begin; f < end; ++f) {
      absl::StatusOr<PointCloud> c = recorded.Scan(static_cast<int>(f));
      if (!c.ok()) {
        errors[f] = c.status();
        continue;
      }
      ProjectionOptions po;
      po.with_attributes = false;
      drive.ranges[f] = projector.Project(*c, po).range;
    }
  });
  for (const absl::Status& s : errors) LIDARCAST_RETURN_IF_ERROR(s);
  if (recorded.has_poses()) drive.poses = recorded.poses();
  std::vector<double> steps;
  const std::vector<int64_t>& stamps = recorded.timestamps_us();
  for (size_t f = 1; f < stamps.size(); ++f) {
    if (stamps[f] > stamps[f - 1])
      steps.push_back(1e-6 * static_cast<double>(stamps[f] - stamps[f - 1]));
  }
  if (!steps.empty()) {
    std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
    drive.period_s = steps[steps.size() / 2];
  }
  ScanOdometry odometry;
  for (const std::vector<float>& ranges : drive.ranges)
    drive.odometry_poses.push_back(odometry.Register(projector.Reproject(ranges)).pose);
  return drive;
}

absl::StatusOr<FusionExamples> CollectFusionExamples(const FusionDrive& drive,
                                                     const RangeProjector& projector,
                                                     const FusionExampleOptions& o) {
  const int span = o.past_frames + o.future_frames;
  const std::vector<int> starts =
      WindowStarts(static_cast<int>(drive.ranges.size()), span, o.max_windows);
  const std::vector<Eigen::Vector3f>& dirs = projector.PixelDirections(PixelAnchor::kCenter);
  FusionExamples out;
  std::vector<bool> modes;
  if (o.with_poses && !drive.poses.empty()) modes.push_back(true);
  if (o.with_icp) modes.push_back(false);
  std::vector<float> features;
  for (bool posed : modes) {
    for (int t : starts) {
      const PredictorInput in = WindowInput(drive, t, o.past_frames, posed);
      LIDARCAST_ASSIGN_OR_RETURN(WindowCandidates c,
                                 RenderFusionCandidates(in, projector, o.future_frames));
      KeepNewestWithin(o.newest_within_m, projector, &c);
      if (c.motion.translation().norm() < o.constant_velocity_below_m) continue;
      for (int k = 0; k < o.future_frames; ++k) {
        const PointCloud truth = projector.Reproject(drive.ranges[t + o.past_frames + k]);
        if (truth.points.empty()) continue;
        const PointKdTree tree(truth.points);
        FusionFeatures(c, k, projector, &features);
        const ExampleStep step{features, c.steps[k], c.steps[k].Newest(*c.newest), tree, dirs};
        // The frames that keep constant velocity's points train the filling of the others only.
        const bool cv_kept = k < o.constant_velocity_steps;
        std::vector<int64_t> pixel_ids;
        for (int64_t i = 0; i < static_cast<int64_t>(dirs.size()); ++i) {
          const float* f = features.data() + i * kFusionFeatures;
          const bool has_candidate = f[0] > 0 || f[1] > 0 || f[2] > 0;
          if (has_candidate && !(cv_kept && f[0] > 0)) pixel_ids.push_back(i);
        }
        sim::Rng rng(sim::HashSeed(o.seed, static_cast<uint64_t>(t), static_cast<uint64_t>(k),
                                   posed ? 1 : 2));
        const int weight = cv_kept || o.constant_velocity_steps == 0 ? 1 : o.full_choice_weight;
        SamplePixels(step, std::move(pixel_ids), static_cast<int64_t>(o.pixels_per_step) * weight,
                     &rng, o, &out);
      }
    }
  }
  return out;
}

absl::StatusOr<FusionSelector> TrainFusionSelector(const std::vector<const FusionExamples*>& data,
                                                   const SelectorTrainingOptions& o) {
  int64_t rows = 0;
  for (const FusionExamples* d : data) rows += d->rows;
  if (rows == 0) return absl::InvalidArgumentError("no training pixels");
  FusionSelector selector;
  try {
    torch::manual_seed(o.seed);
    torch::Tensor x = torch::empty({rows, kFusionFeatures});
    torch::Tensor cost = torch::empty({rows, kFusionChoices});
    int64_t at = 0;
    for (const FusionExamples* d : data) {
      if (d->rows == 0) continue;
      std::memcpy(x[at].data_ptr<float>(), d->features.data(), d->features.size() * sizeof(float));
      std::memcpy(cost[at].data_ptr<float>(), d->costs.data(), d->costs.size() * sizeof(float));
      at += d->rows;
    }
    const torch::Tensor mean = x.mean(0);
    const torch::Tensor std = x.std(0) + 1e-3;
    x = (x - mean) / std;
    const torch::Tensor absent = cost < 0;
    const torch::Tensor costs = cost.clamp_min(0);
    torch::nn::Sequential net;
    int inputs = kFusionFeatures;
    std::vector<torch::nn::Linear> linears;
    for (int h : o.hidden) {
      linears.push_back(torch::nn::Linear(inputs, h));
      net->push_back(linears.back());
      net->push_back(torch::nn::ReLU());
      inputs = h;
    }
    linears.push_back(torch::nn::Linear(inputs, kFusionChoices));
    net->push_back(linears.back());
    torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(o.learning_rate));
    for (int it = 0; it < o.iterations; ++it) {
      const torch::Tensor b =
          torch::randint(rows, {std::min<int64_t>(o.batch, rows)}, torch::kLong);
      const torch::Tensor logits =
          net->forward(x.index_select(0, b)).masked_fill(absent.index_select(0, b), -1e9);
      const torch::Tensor loss =
          (torch::softmax(logits, -1) * costs.index_select(0, b)).sum(-1).mean();
      adam.zero_grad();
      loss.backward();
      adam.step();
    }
    selector.mean.assign(mean.data_ptr<float>(), mean.data_ptr<float>() + kFusionFeatures);
    selector.std.assign(std.data_ptr<float>(), std.data_ptr<float>() + kFusionFeatures);
    for (torch::nn::Linear& l : linears) {
      DenseLayer d;
      const torch::Tensor w = l->weight.detach().contiguous();
      const torch::Tensor bias = l->bias.detach().contiguous();
      d.outputs = static_cast<int>(w.size(0));
      d.inputs = static_cast<int>(w.size(1));
      d.weight.assign(w.data_ptr<float>(), w.data_ptr<float>() + w.numel());
      d.bias.assign(bias.data_ptr<float>(), bias.data_ptr<float>() + bias.numel());
      selector.layers.push_back(std::move(d));
    }
  } catch (const c10::Error& e) {
    return absl::InternalError(absl::StrCat("training the selector: ", e.what_without_backtrace()));
  }
  LIDARCAST_RETURN_IF_ERROR(selector.Validate());
  return selector;
}

const char* FusionMethodName(int method) {
  switch (method) {
    case 0:
      return "fusion";
    case 1:
      return "constant_velocity";
    default:
      return "ray_tracing";
  }
}

absl::StatusOr<std::vector<FusionWindowResult>> EvaluateFusion(
    const FusionDrive& drive, const RangeProjector& projector, const FusionSelector& selector,
    bool with_poses, int past, int future, int max_windows,
    const std::function<void()>& on_window) {
  std::vector<FusionWindowResult> out;
  std::vector<float> features;
  for (int t : WindowStarts(static_cast<int>(drive.ranges.size()), past + future, max_windows)) {
    const PredictorInput in = WindowInput(drive, t, past, with_poses);
    LIDARCAST_ASSIGN_OR_RETURN(WindowCandidates c, RenderFusionCandidates(in, projector, future));
    KeepNewestWithin(selector.newest_within_m, projector, &c);
    FusionWindowResult r;
    r.first_frame = t;
    r.with_poses = with_poses && !drive.poses.empty();
    const std::vector<Pose>& poses = drive.poses.empty() ? drive.odometry_poses : drive.poses;
    if (static_cast<int>(poses.size()) >= t + past + future) {
      std::vector<Pose> motions;
      for (int f = t; f + 1 < t + past + future; ++f)
        motions.push_back(RelativeMotion(poses[f], poses[f + 1]));
      r.regime = ClassifyDrivingRegime(motions, drive.period_s);
    }
    for (int k = 0; k < future; ++k) {
      const ChamferTarget truth(projector.Reproject(drive.ranges[t + past + k]).points);
      FusionFeatures(c, k, projector, &features);
      const std::vector<float> fused =
          FusedRanges(selector, c, k, SelectFusionChoices(selector, features));
      const std::vector<float>* images[kFusionMethods] = {&fused, &c.steps[k].constant_velocity,
                                                          &c.steps[k].ray_tracing};
      for (int m = 0; m < kFusionMethods; ++m) {
        const PointCloud pred = projector.Reproject(*images[m]);
        if (pred.points.empty()) {  // nothing predicted: no distance (NaN), left out of means
          r.chamfer[m].push_back(std::nan(""));
          continue;
        }
        absl::StatusOr<ChamferResult> d = ChamferDistance(pred.points, truth);
        if (!d.ok()) return d.status();
        r.chamfer[m].push_back(d->distance);
      }
    }
    out.push_back(std::move(r));
    if (on_window) on_window();
  }
  return out;
}

}  // namespace lidarcast
