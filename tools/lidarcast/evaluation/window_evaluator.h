// lidarcast-eval's measurement: each window's predictions by the model and the baselines, their
// Chamfer distances against the true next scans per step, and the first window's pictures.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/evaluation/eval_drives.h"
#include "lidarcast/evaluation/eval_options.h"
#include "lidarcast/evaluation/eval_setup.h"
#include "lidarcast/geometry/chamfer.h"
#include "lidarcast/geometry/driving_regime.h"
#include "lidarcast/geometry/scan_odometry.h"
#include "lidarcast/predict/fused_predictor.h"
#include "lidarcast/predict/fusion_candidates.h"
#include "lidarcast/predict/predictor.h"

namespace lidarcast {

// The model's answers in the tables and JSON ("model: NAME" above the tables says which model).
inline constexpr char kModelMethod[] = "model";

// The identity, constant-velocity and ray-tracing baselines' names, in that order.
std::vector<std::string> EvaluatedBaselines();

// What one method scored over the windows.
struct MethodStats {
  std::vector<std::vector<double>> full;  // [step][sample]
  std::vector<double> sampled32, sampled65;
  std::vector<double> range_loss, mask_loss;
};

struct WindowRecord {
  size_t drive = 0;
  int first_frame = 0;
  DrivingRegime regime;
  std::map<std::string, std::vector<double>> chamfer;  // [method][step], NaN where none
};

struct EvalResults {
  std::map<std::string, MethodStats> stats;
  std::vector<WindowRecord> records;
  double seconds = 0;
};

// Ranges as a prediction that keeps every pixel with a range.
PredictorOutput WithFullMask(std::vector<std::vector<float>> ranges);

class WindowEvaluator {
 public:
  // methods: kModelMethod (with a model) and EvaluatedBaselines(). model_prior: the model's
  // prior (ray tracing, or a fusion model's choice among the baselines' points), or null.
  WindowEvaluator(const EvalOptions& options, const EvalSetup& setup, const EvalDrives& drives,
                  std::vector<std::string> methods, const Predictor* model_prior, IcpOptions icp);

  // Window k of the n spread evenly over the split; pictures (into options.out_dir) of k == 0.
  absl::Status EvaluateWindow(int64_t k, int64_t n);

  EvalResults& results() { return results_; }

 private:
  // The newest scan at every step: one cloud and tree a window.
  struct IdentityCache {
    PointCloud cloud;
    std::vector<int32_t> pixels;
    std::shared_ptr<const ChamferTarget> tree;
  };

  absl::StatusOr<PredictorOutput> PredictWithModel(const EvalDrive& drive, int t,
                                                   const PredictorInput& in,
                                                   const WindowCandidates& candidates,
                                                   const PredictorOutput& ray_tracing);
  absl::Status ScoreStep(int64_t k, size_t q, int t, int f,
                         const std::map<std::string, PredictorOutput>& outputs,
                         IdentityCache* identity, WindowRecord* record);
  absl::Status WritePictures(size_t mi, int t, int f, const PredictorOutput& o,
                             const PointCloud& pred, const ChamferTarget& truth,
                             const std::vector<float>& own_truth);

  const EvalOptions& options_;
  const EvalSetup& setup_;
  const EvalDrives& drives_;
  const std::vector<std::string> methods_;
  const std::vector<std::string> baselines_;
  const Predictor* const model_prior_;
  const IcpOptions icp_;
  const std::filesystem::path out_;
  const int64_t pixels_;  // of the model's range image
  bool reuse_ray_tracing_ = false;
  const FusedPredictor* reuse_fusion_ = nullptr;
  ReprojectionOptions ro_;
  // Consecutive windows share their future frames: each true frame's KD-tree is built once.
  std::map<std::pair<size_t, int>, std::shared_ptr<const ChamferTarget>> truth_trees_;
  EvalResults results_;
};

}  // namespace lidarcast
