#include "lidarcast/client_tools/online_evaluation.h"

#include <cstdio>
#include <filesystem>
#include <utility>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "lidarcast/client/client.h"
#include "lidarcast/geometry/chamfer.h"
#include "lidarcast/io/kitti_io.h"
#include "lidarcast/io/ply.h"
#include "lidarcast/viz/render.h"

namespace lidarcast::client {
namespace {

namespace fs = std::filesystem;

absl::Status WritePrediction(const fs::path& dir, const std::string& format, uint64_t frame,
                             int step, const PointCloud& cloud) {
  const std::string stem = absl::StrFormat("%06d_step%d", frame, step);
  if (format == "ply") return WritePly(dir / (stem + ".ply"), cloud);
  return WriteKittiScan(dir / (stem + ".bin"), cloud);
}

}  // namespace

PointCloud GroundTruth(const RangeProjector& projector, const PointCloud& scan) {
  ProjectionOptions o;
  o.with_attributes = false;
  return projector.Reproject(projector.Project(scan, o));
}

OnlineEvaluator::OnlineEvaluator(EvaluationSetup setup, const v1::ModelInfo& info,
                                 const RangeProjector& projector,
                                 const std::vector<PointCloud>& scans)
    : setup_(std::move(setup)),
      info_(info),
      projector_(projector),
      scans_(scans),
      frames_(static_cast<int>(scans.size())),
      sent_(scans.size()) {}

void OnlineEvaluator::MarkSent(int frame, Clock::time_point when) {
  absl::MutexLock lock(&mutex_);
  sent_[frame] = when;
}

void OnlineEvaluator::CountDropped() {
  absl::MutexLock lock(&mutex_);
  ++results_.dropped;
  ++results_.answered;
}

void OnlineEvaluator::CountRefused(const std::string& why) {
  absl::MutexLock lock(&mutex_);
  ++results_.errors[absl::StrCat("dropped by the client: ", why)];
  ++results_.answered;
}

int OnlineEvaluator::predictions() const {
  absl::MutexLock lock(&mutex_);
  return results_.predictions;
}

OnlineResults OnlineEvaluator::Results() const {
  absl::MutexLock lock(&mutex_);
  return results_;
}

void OnlineEvaluator::Evaluate(const StreamAnswer& a) {
  const int frame = static_cast<int>(a.sequence);
  {
    absl::MutexLock lock(&mutex_);
    ++results_.answered;
    if (frame < 0 || frame >= frames_) return;
    results_.latency.push_back(std::chrono::duration<double>(a.received - sent_[frame]).count());
    if (a.response.has_warming_up()) {
      ++results_.warming;
      if (!a.response.warming_up().gap().empty()) ++results_.rewarms;
      return;
    }
    if (a.response.has_error()) {
      ++results_.errors[absl::StrCat(a.response.error().code(), " ", a.response.error().message())];
      return;
    }
    CountPrediction(frame, a.response.prediction());
  }
  const v1::Prediction& p = a.response.prediction();
  absl::StatusOr<std::vector<PointCloud>> clouds = PredictionClouds(p, info_);
  if (!clouds.ok()) return;
  const StepScores scores = ScoreSteps(frame, p, *clouds);
  absl::MutexLock lock(&mutex_);
  if (scores.write_failed) results_.write_failed = true;
  auto& by_step =
      p.filled_inputs() > 0 ? results_.chamfer_filled_by_step : results_.chamfer_by_step;
  for (const auto& [step, distance] : scores.chamfer) by_step[step].push_back(distance);
}

void OnlineEvaluator::CountPrediction(int frame, const v1::Prediction& p) {
  ++results_.predictions;
  if (results_.answered_by.empty()) results_.answered_by = p.predictor();
  for (const v1::SensorMismatch& m : p.sensor_mismatch()) {
    if (results_.sensor_mismatch[m.reason()]++ == 0) {
      std::fprintf(stderr, "warning: the server says scan %d does not fit its model's sensor: %s\n",
                   frame, m.message().c_str());
    }
  }
  if (p.filled_inputs() > 0) ++results_.filled_predictions;
  results_.server_total.push_back(p.timings().total_seconds());
  results_.inference.push_back(p.timings().inference_seconds());
}

OnlineEvaluator::StepScores OnlineEvaluator::ScoreSteps(
    int frame, const v1::Prediction& p, const std::vector<PointCloud>& clouds) const {
  StepScores scores;
  for (size_t s = 0; s < clouds.size(); ++s) {
    const int future = frame + static_cast<int>(s) + 1;
    if (!setup_.out.empty() &&
        !WritePrediction(setup_.out, setup_.format, frame, s + 1, clouds[s]).ok()) {
      scores.write_failed = true;
    }
    if (future >= frames_ || clouds[s].empty()) continue;
    const PointCloud gt = GroundTruth(projector_, scans_[future]);
    if (gt.empty()) continue;
    const bool last_step = s + 1 == clouds.size();
    if (!setup_.bev_png.empty() && frame == setup_.bev_frame && (s == 0 || last_step)) {
      const std::string png = absl::StrCat(setup_.bev_png, "_step", s + 1, ".png");
      BirdsEyeOptions bev;
      bev.title = absl::StrCat("frame ", frame, ", step ", s + 1, " (+",
                               (s + 1) * p.period_us() / 1000, " ms)");
      if (!WritePng(png, RenderBirdsEye(gt, &clouds[s], bev)).ok()) scores.write_failed = true;
    }
    absl::StatusOr<ChamferResult> cd = ChamferDistance(clouds[s].points, gt.points);
    if (cd.ok()) scores.chamfer[static_cast<int>(s) + 1] = cd->distance;
  }
  return scores;
}

}  // namespace lidarcast::client
