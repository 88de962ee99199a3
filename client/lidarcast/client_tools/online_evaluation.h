// lidarcast-client's online evaluation (the paper's self-supervised one): each answer against
// the real scans that followed the one it answers. It keeps the latencies and, for each
// prediction, each step's Chamfer distance to the real future scan; it writes the predicted
// clouds and the bird's-eye views of one frame where asked. Thread-safe.
#pragma once

#include <chrono>
#include <map>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "lidarcast/client/sensor_stream.h"
#include "lidarcast/geometry/point_cloud.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/v1/lidarcast.pb.h"

namespace lidarcast::client {

struct OnlineResults {
  std::map<int, std::vector<double>> chamfer_by_step;         // windows of P sent scans
  std::map<int, std::vector<double>> chamfer_filled_by_step;  // windows with filled inputs
  std::vector<double> latency, server_total, inference;       // seconds
  std::map<std::string, int> errors;           // "CODE message", or a scan the client dropped
  std::map<std::string, int> sensor_mismatch;  // answers the server flagged, by reason
  std::string answered_by;                     // the answers' predictor (NAME/VERSION for a model)
  int answered = 0;                            // scans answered, dropped or refused
  int predictions = 0, warming = 0;
  int dropped = 0, filled_predictions = 0, rewarms = 0;  // --drop_rate
  bool write_failed = false;
};

// How answers are evaluated besides against the scans.
struct EvaluationSetup {
  std::string out;  // folder for the predicted clouds; empty: none written
  std::string format = "bin";
  std::string bev_png;  // prefix of the bird's-eye views; empty: none drawn
  int bev_frame = 0;    // the frame they show
};

// The ground truth of a step as the evaluation takes it: the real scan, projected into the
// model's range image and re-projected.
PointCloud GroundTruth(const RangeProjector& projector, const PointCloud& scan);

class OnlineEvaluator {
 public:
  using Clock = std::chrono::steady_clock;

  // Scan i of the drive is scans[i]; `info` (the server's model) decodes the predictions. Keeps
  // references to `info`, `projector` and `scans`.
  OnlineEvaluator(EvaluationSetup setup, const v1::ModelInfo& info, const RangeProjector& projector,
                  const std::vector<PointCloud>& scans);

  // Scan `frame` went (or was to go) at `when`: its answer's latency counts from then.
  void MarkSent(int frame, Clock::time_point when);
  // A scan the link lost (--drop_rate): never sent, counted as answered.
  void CountDropped();
  // A scan the client dropped because the server is behind, and why.
  void CountRefused(const std::string& why);
  void Evaluate(const StreamAnswer& answer);

  int predictions() const;
  OnlineResults Results() const;

 private:
  // What scoring a prediction adds to the results.
  struct StepScores {
    std::map<int, double> chamfer;  // by step
    bool write_failed = false;
  };
  void CountPrediction(int frame, const v1::Prediction& p) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);
  // Writes the predicted clouds and the bird's-eye views, scores each step against its scan.
  // Without the lock: a step's Chamfer distance takes long, and the sender marks scans sent
  // meanwhile.
  StepScores ScoreSteps(int frame, const v1::Prediction& p,
                        const std::vector<PointCloud>& clouds) const ABSL_LOCKS_EXCLUDED(mutex_);

  const EvaluationSetup setup_;
  const v1::ModelInfo& info_;
  const RangeProjector& projector_;
  const std::vector<PointCloud>& scans_;
  const int frames_;
  mutable absl::Mutex mutex_;
  std::vector<Clock::time_point> sent_ ABSL_GUARDED_BY(mutex_);  // per frame
  OnlineResults results_ ABSL_GUARDED_BY(mutex_);
};

}  // namespace lidarcast::client
