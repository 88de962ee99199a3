// The server's Prometheus metrics (prometheus-cpp), registered once and updated from the RPC
// handlers and the batcher. Names follow the Prometheus conventions: lidarcast_*_total counters,
// *_seconds histograms.
#pragma once

#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <map>
#include <memory>
#include <mutex>
#include <string>

namespace lidarcast::server {

struct ModelLabels {
  std::string model, sensor, device, precision;
  int past_frames = 0, future_frames = 0;
};

class ServerMetrics {
 public:
  explicit ServerMetrics(const ModelLabels& model);

  std::shared_ptr<prometheus::Registry> registry() const { return registry_; }
  // The text exposition format, as /metrics serves it.
  std::string Serialize() const;

  // One finished call (unary) or one answered scan (streams), by RPC and status code name.
  void RecordRequest(const std::string& rpc, const std::string& code, double seconds);
  void RecordQueueWait(double seconds) { queue_wait_->Observe(seconds); }
  void RecordInference(const std::string& predictor, int batch_size, double seconds);
  void RecordPointsPerScan(double points) { points_per_scan_->Observe(points); }
  // Time a scan or its window spent in one stage of serving: one of kStages.
  static constexpr const char* kStages[] = {"decode",     "registration", "window",
                                            "candidates", "choice",       "encode"};
  void RecordStage(const std::string& stage, double seconds);
  void RecordDropped(const std::string& reason);
  // A scan unlike its model's sensor (sensor_mismatch.h), one count per reason.
  void RecordSensorMismatch(const std::string& model, const std::string& reason);
  // A gap between a session's scans: `missing` scans lost, the window restarted or filled.
  void RecordGap(bool restarted, int64_t missing);
  void SetActiveSessions(double n) { active_sessions_->Set(n); }
  void SetQueueDepth(double n) { queue_depth_->Set(n); }
  // One prediction of a network version (labels model, version).
  void RecordModelPrediction(const std::string& model, int64_t version);
  // Network versions resident: serving, and superseded but still finishing their windows.
  void SetResidentModelVersions(double n) { resident_versions_->Set(n); }

 private:
  std::shared_ptr<prometheus::Registry> registry_;
  prometheus::Family<prometheus::Counter>* requests_;
  prometheus::Family<prometheus::Histogram>* latency_;
  prometheus::Family<prometheus::Histogram>* inference_;
  prometheus::Family<prometheus::Counter>* dropped_;
  prometheus::Counter* gaps_rewarmed_;
  prometheus::Counter* gaps_filled_;
  prometheus::Counter* missing_scans_;
  prometheus::Histogram* queue_wait_;
  prometheus::Histogram* batch_size_;
  prometheus::Histogram* points_per_scan_;
  std::map<std::string, prometheus::Histogram*> stages_;  // filled once, read-only after
  prometheus::Gauge* active_sessions_;
  prometheus::Gauge* queue_depth_;
  prometheus::Gauge* resident_versions_;
  prometheus::Family<prometheus::Counter>* model_predictions_;
  prometheus::Family<prometheus::Counter>* sensor_mismatch_;
  std::mutex mutex_;  // guards the lazily added label combinations below
  std::map<std::pair<std::string, std::string>, prometheus::Counter*> request_counters_;
  std::map<std::string, prometheus::Histogram*> latency_by_rpc_;
  std::map<std::string, prometheus::Histogram*> inference_by_predictor_;
  std::map<std::string, prometheus::Counter*> dropped_by_reason_;
  std::map<std::pair<std::string, int64_t>, prometheus::Counter*> predictions_by_version_;
  std::map<std::pair<std::string, std::string>, prometheus::Counter*> mismatches_;
};

}  // namespace lidarcast::server
