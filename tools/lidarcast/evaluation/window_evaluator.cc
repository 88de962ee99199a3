#include "lidarcast/evaluation/window_evaluator.h"

#include <torch/torch.h>

#include <cmath>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/evaluation/side_by_side.h"
#include "lidarcast/predict/baselines.h"
#include "lidarcast/predict/engine_predictor.h"
#include "lidarcast/train/losses.h"
#include "lidarcast/viz/render.h"

namespace lidarcast {

namespace fs = std::filesystem;

std::vector<std::string> EvaluatedBaselines() {
  return {BaselineName(BaselineKind::kIdentity), BaselineName(BaselineKind::kConstantVelocity),
          BaselineName(BaselineKind::kRayTracing)};
}

PredictorOutput WithFullMask(std::vector<std::vector<float>> ranges) {
  PredictorOutput o;
  for (const auto& r : ranges) {
    std::vector<float> m(r.size());
    for (size_t i = 0; i < r.size(); ++i) m[i] = r[i] > 0 ? 1.0f : 0.0f;
    o.mask_prob.push_back(std::move(m));
  }
  o.ranges = std::move(ranges);
  return o;
}

WindowEvaluator::WindowEvaluator(const EvalOptions& options, const EvalSetup& setup,
                                 const EvalDrives& drives, std::vector<std::string> methods,
                                 const Predictor* model_prior, IcpOptions icp)
    : options_(options),
      setup_(setup),
      drives_(drives),
      methods_(std::move(methods)),
      baselines_(EvaluatedBaselines()),
      model_prior_(model_prior),
      icp_(icp),
      out_(options.out_dir),
      pixels_(static_cast<int64_t>(setup.sensor.height) * setup.sensor.width) {
  reuse_ray_tracing_ = setup.same_size && setup.engine &&
                       setup.engine->metadata().network.prior == PriorKind::kRayTracing;
  // A fusion model at the evaluation's size chooses among the very candidates rendered here.
  reuse_fusion_ = setup.same_size ? dynamic_cast<const FusedPredictor*>(model_prior) : nullptr;
  ro_.mask_threshold = setup.engine ? setup.engine->metadata().network.mask_threshold : 0.5f;
  if (options.mask_threshold > 0) ro_.mask_threshold = static_cast<float>(options.mask_threshold);
  for (const auto& m : methods_) results_.stats[m].full.assign(setup.future, {});
}

absl::Status WindowEvaluator::EvaluateWindow(int64_t k, int64_t n) {
  const auto [q, t] = drives_.windows[k * drives_.windows.size() / n];
  const EvalDrive& fr = drives_.data[q];
  const int past = setup_.past, future = setup_.future;
  WindowRecord& record = results_.records.emplace_back();
  record.drive = q;
  record.first_frame = t;
  record.regime = WindowRegime(fr, t, past + future);
  for (const auto& m : methods_) record.chamfer[m].assign(future, std::nan(""));
  PredictorInput in;
  in.past_ranges.assign(fr.truth_ranges.begin() + t, fr.truth_ranges.begin() + t + past);
  if (!fr.poses.empty()) in.past_poses.assign(fr.poses.begin() + t, fr.poses.begin() + t + past);
  std::map<std::string, PredictorOutput> outputs;
  LIDARCAST_ASSIGN_OR_RETURN(const WindowCandidates candidates,
                             RenderFusionCandidates(in, *setup_.truth_projector, future, icp_));
  {
    std::vector<std::vector<float>> cv, rt;
    for (const StepCandidates& s : candidates.steps) {
      cv.push_back(s.constant_velocity);
      rt.push_back(s.ray_tracing);
    }
    outputs[baselines_[0]] =
        WithFullMask(std::vector<std::vector<float>>(future, in.past_ranges.back()));
    outputs[baselines_[1]] = WithFullMask(std::move(cv));
    outputs[baselines_[2]] = WithFullMask(std::move(rt));
  }
  if (setup_.engine) {
    LIDARCAST_ASSIGN_OR_RETURN(outputs[kModelMethod],
                               PredictWithModel(fr, t, in, candidates, outputs["ray_tracing"]));
  }
  IdentityCache identity;
  for (int f = 0; f < future; ++f) {
    LIDARCAST_RETURN_IF_ERROR(ScoreStep(k, q, t, f, outputs, &identity, &record));
  }
  return absl::OkStatus();
}

// The model's prediction of the window; its range and mask losses go to the model's stats.
absl::StatusOr<PredictorOutput> WindowEvaluator::PredictWithModel(
    const EvalDrive& fr, int t, const PredictorInput& in, const WindowCandidates& candidates,
    const PredictorOutput& ray_tracing) {
  const SensorConfig& sensor = setup_.sensor;
  const int past = setup_.past, future = setup_.future;
  PredictorInput model_in = in;
  model_in.past_ranges.assign(fr.ranges.begin() + t, fr.ranges.begin() + t + past);
  const torch::Tensor x = StackRangeImages({&model_in.past_ranges}, sensor.height, sensor.width);
  torch::Tensor prior;
  if (model_prior_) {
    PredictorOutput computed;
    if (reuse_fusion_ != nullptr) {
      computed = reuse_fusion_->Choose(candidates);
    } else if (!reuse_ray_tracing_) {
      LIDARCAST_ASSIGN_OR_RETURN(computed, PredictPrior(*model_prior_, model_in));
    }
    prior = StackRangeImages({reuse_ray_tracing_ ? &ray_tracing.ranges : &computed.ranges},
                             sensor.height, sensor.width);
  }
  LIDARCAST_ASSIGN_OR_RETURN(EnginePrediction y, setup_.engine->Predict(x, {}, prior));
  PredictorOutput o;
  torch::Tensor gt = torch::empty({1, future, sensor.height, sensor.width});
  for (int f = 0; f < future; ++f) {
    const torch::Tensor r = y.range[0][f].cpu().contiguous(),
                        m = y.mask_prob[0][f].cpu().contiguous();
    o.ranges.emplace_back(r.data_ptr<float>(), r.data_ptr<float>() + pixels_);
    o.mask_prob.emplace_back(m.data_ptr<float>(), m.data_ptr<float>() + pixels_);
    std::memcpy(gt[0][f].data_ptr<float>(), fr.ranges[t + past + f].data(),
                pixels_ * sizeof(float));
  }
  MethodStats& model_stats = results_.stats[kModelMethod];
  model_stats.range_loss.push_back(RangeLoss(y.range.cpu(), gt).item<double>());
  model_stats.mask_loss.push_back(MaskLoss(y.mask_logits.cpu(), gt).item<double>());
  return o;
}

// Step f of window k (drive q from frame t): every method's cloud, its Chamfer distance to the
// truth's, and the pictures of the first window's last step.
absl::Status WindowEvaluator::ScoreStep(int64_t k, size_t q, int t, int f,
                                        const std::map<std::string, PredictorOutput>& outputs,
                                        IdentityCache* identity, WindowRecord* record) {
  const EvalDrive& fr = drives_.data[q];
  const int past = setup_.past;
  const RangeProjector& projector = *setup_.projector;
  const RangeProjector& truth_projector = *setup_.truth_projector;
  // One KD-tree of the truth per step, shared by every method; the trees of the truth and of
  // every method's prediction are built side by side (each build is single-threaded).
  const std::vector<float>& truth_range = fr.truth_ranges[t + past + f];
  std::vector<PointCloud> preds(methods_.size());
  std::vector<std::vector<int32_t>> pixels(methods_.size());
  std::vector<std::shared_ptr<const ChamferTarget>> trees(methods_.size() + 1);
  const std::pair<size_t, int> truth_key(q, t + past + f);
  for (auto it = truth_trees_.begin(); it != truth_trees_.end();) {
    it = it->first.first != q || it->first.second < t + past ? truth_trees_.erase(it) : ++it;
  }
  if (auto it = truth_trees_.find(truth_key); it != truth_trees_.end()) trees.back() = it->second;
  RunSideBySide(methods_.size() + 1, [&](size_t i) {
    if (i == methods_.size()) {
      if (!trees[i]) {
        trees[i] = std::make_shared<ChamferTarget>(truth_projector.Reproject(truth_range).points);
      }
      return;
    }
    const PredictorOutput& o = outputs.at(methods_[i]);
    const RangeProjector& own = methods_[i] == kModelMethod ? projector : truth_projector;
    if (methods_[i] == baselines_[0] && identity->tree) {
      preds[i] = identity->cloud;
      pixels[i] = identity->pixels;
      trees[i] = identity->tree;
      return;
    }
    preds[i] = own.Reproject(o.ranges[f], o.mask_prob[f], ro_, &pixels[i]);
    trees[i] = std::make_shared<ChamferTarget>(preds[i].points);
  });
  for (size_t i = 0; i < methods_.size(); ++i) {
    if (methods_[i] == baselines_[0] && !identity->tree) {
      identity->cloud = preds[i];
      identity->pixels = pixels[i];
      identity->tree = trees[i];
    }
  }
  truth_trees_[truth_key] = trees.back();
  const ChamferTarget& truth = *trees.back();
  // Every method's Chamfer distance, exact, sharing the distances of points that methods
  // share (the fusion model's points are the baselines'; ray tracing keeps many of constant
  // velocity's): the model last, cells are pixels of the truth's grid (none for a model at
  // another size).
  std::vector<size_t> order;
  for (size_t mi = 0; mi < methods_.size(); ++mi) {
    if (methods_[mi] != kModelMethod) order.push_back(mi);
  }
  for (size_t mi = 0; mi < methods_.size(); ++mi) {
    if (methods_[mi] == kModelMethod) order.push_back(mi);
  }
  std::vector<PredictionWithCells> shared;
  for (size_t mi : order) {
    const bool own_grid = methods_[mi] != kModelMethod || setup_.same_size;
    shared.push_back({trees[mi].get(), own_grid ? &pixels[mi] : nullptr});
  }
  std::vector<absl::StatusOr<ChamferResult>> chamfer(methods_.size(), ChamferResult{});
  {
    std::vector<absl::StatusOr<ChamferResult>> ordered = ChamferDistances(shared, truth);
    for (size_t j = 0; j < order.size(); ++j) chamfer[order[j]] = std::move(ordered[j]);
  }
  for (size_t mi = 0; mi < methods_.size(); ++mi) {
    const std::string& m = methods_[mi];
    const PointCloud& pred = preds[mi];
    if (k == 0 && f == setup_.future - 1) {
      const std::vector<float>& own_truth =
          m == kModelMethod ? fr.ranges[t + past + f] : truth_range;
      LIDARCAST_RETURN_IF_ERROR(WritePictures(mi, t, f, outputs.at(m), pred, truth, own_truth));
    }
    if (pred.points.empty()) continue;
    const absl::StatusOr<ChamferResult>& c = chamfer[mi];
    if (!c.ok()) continue;
    MethodStats& s = results_.stats[m];
    s.full[f].push_back(c->distance);
    record->chamfer[m][f] = c->distance;
    if (options_.sampled) {
      // Clouds no larger than the sample are taken whole: the full result is the answer.
      auto sampled = [&](int64_t n) {
        const bool whole = static_cast<int64_t>(pred.size()) <= n &&
                           static_cast<int64_t>(truth.points().size()) <= n;
        return whole ? c->distance
                     : SampledChamferDistance(pred.points, truth.points(), n, k)->distance;
      };
      s.sampled32.push_back(sampled(32768));
      s.sampled65.push_back(sampled(65536));
    }
  }
  return absl::OkStatus();
}

// bev_METHOD.png and strip_METHOD.png of method mi's prediction at step f of window t.
absl::Status WindowEvaluator::WritePictures(size_t mi, int t, int f, const PredictorOutput& o,
                                            const PointCloud& pred, const ChamferTarget& truth,
                                            const std::vector<float>& own_truth) {
  const std::string& m = methods_[mi];
  const RangeProjector& own = m == kModelMethod ? *setup_.projector : *setup_.truth_projector;
  BirdsEyeOptions bev;
  bev.title = absl::StrCat(m, ", step ", f + 1, " (window ", t, ")");
  bev.prediction_label = m;
  LIDARCAST_RETURN_IF_ERROR(WritePng(out_ / ("bev_" + m + ".png"),
                                     RenderBirdsEye(PointCloud{truth.points(), {}}, &pred, bev)));
  const int64_t own_pixels = static_cast<int64_t>(own.height()) * own.width();
  RangeRenderOptions rr;
  rr.max_range = static_cast<float>(setup_.sensor.max_range_m);
  std::vector<float> masked(own_pixels), gt_mask(own_pixels), pred_mask(own_pixels);
  for (int64_t i = 0; i < own_pixels; ++i) {
    const bool kept = o.mask_prob[f][i] >= ro_.mask_threshold;
    masked[i] = kept ? o.ranges[f][i] : -1.0f;
    gt_mask[i] = own_truth[i] > 0 ? rr.max_range : 0.1f;
    pred_mask[i] = kept ? rr.max_range : 0.1f;
  }
  // Strip: true range, masked prediction, predicted range, true mask, predicted mask.
  std::vector<float> strip;
  for (const std::vector<float>* img : std::initializer_list<const std::vector<float>*>{
           &own_truth, &masked, &o.ranges[f], &gt_mask, &pred_mask})
    strip.insert(strip.end(), img->begin(), img->end());
  return WritePng(out_ / ("strip_" + m + ".png"),
                  RenderRangeImage(strip, 5 * own.height(), own.width(), rr));
}

}  // namespace lidarcast
