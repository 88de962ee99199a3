#include "lidarcast/server/server_metrics.h"

#include <prometheus/text_serializer.h>

#include <sstream>

namespace lidarcast::server {
namespace {

prometheus::Histogram::BucketBoundaries LatencyBuckets() {
  return {0.001, 0.0025, 0.005, 0.01, 0.02, 0.03, 0.05, 0.075, 0.1, 0.15, 0.2, 0.3, 0.5, 1, 2, 5};
}

}  // namespace

ServerMetrics::ServerMetrics(const ModelLabels& model)
    : registry_(std::make_shared<prometheus::Registry>()) {
  requests_ = &prometheus::BuildCounter()
                   .Name("lidarcast_requests_total")
                   .Help("Finished unary calls and answered stream scans, by RPC and status code")
                   .Register(*registry_);
  latency_ = &prometheus::BuildHistogram()
                  .Name("lidarcast_request_latency_seconds")
                  .Help("From accepting a request (or stream scan) to handing its answer to gRPC")
                  .Register(*registry_);
  inference_ = &prometheus::BuildHistogram()
                    .Name("lidarcast_inference_seconds")
                    .Help("Predictor time per batch")
                    .Register(*registry_);
  sensor_mismatch_ = &prometheus::BuildCounter()
                          .Name("lidarcast_sensor_mismatch_total")
                          .Help(
                              "Scans unlike their model's sensor, by model and reason "
                              "(vertical_fov, range, density)")
                          .Register(*registry_);
  dropped_ = &prometheus::BuildCounter()
                  .Name("lidarcast_dropped_total")
                  .Help(
                      "Work dropped before compute, by reason (expired, cancelled, superseded, "
                      "queue_full)")
                  .Register(*registry_);
  auto& gaps = prometheus::BuildCounter()
                   .Name("lidarcast_scan_gaps_total")
                   .Help(
                       "Gaps between a session's scans (lost scans, irregular timestamps), by "
                       "outcome: the window restarted (rewarmed) or filled")
                   .Register(*registry_);
  gaps_rewarmed_ = &gaps.Add({{"outcome", "rewarmed"}});
  gaps_filled_ = &gaps.Add({{"outcome", "filled"}});
  missing_scans_ = &prometheus::BuildCounter()
                        .Name("lidarcast_missing_scans_total")
                        .Help("Scans found missing in gaps, by sequence number or by time")
                        .Register(*registry_)
                        .Add({});
  auto& stages =
      prometheus::BuildHistogram()
          .Name("lidarcast_stage_seconds")
          .Help(
              "Time per scan in each stage of serving: decode (the request's scan to a range "
              "image), registration (the session odometry), window (the session's past scans "
              "to the predictor's input), candidates (the baselines' points in the future views), "
              "choice (features and selector), encode (the answer); queue wait and predictor "
              "time per batch have their own histograms")
          .Register(*registry_);
  for (const char* stage : kStages) {
    stages_[stage] = &stages.Add({{"stage", stage}}, prometheus::Histogram::BucketBoundaries{
                                                         0.0005, 0.001, 0.002, 0.005, 0.01, 0.015,
                                                         0.02, 0.03, 0.05, 0.075, 0.1, 0.2, 0.5});
  }
  queue_wait_ = &prometheus::BuildHistogram()
                     .Name("lidarcast_queue_wait_seconds")
                     .Help("From submission to the batcher until an engine picks the window up")
                     .Register(*registry_)
                     .Add({}, LatencyBuckets());
  batch_size_ =
      &prometheus::BuildHistogram()
           .Name("lidarcast_batch_size")
           .Help("Windows per engine call")
           .Register(*registry_)
           .Add({}, prometheus::Histogram::BucketBoundaries{1, 2, 3, 4, 6, 8, 12, 16, 24, 32});
  points_per_scan_ =
      &prometheus::BuildHistogram()
           .Name("lidarcast_points_per_scan")
           .Help("Points in accepted point-cloud scans")
           .Register(*registry_)
           .Add({}, prometheus::Histogram::BucketBoundaries{1000, 5000, 10000, 30000, 60000, 100000,
                                                            130000, 200000, 500000});
  active_sessions_ = &prometheus::BuildGauge()
                          .Name("lidarcast_active_sessions")
                          .Help("Sensor sessions held (streams and PredictNext)")
                          .Register(*registry_)
                          .Add({});
  queue_depth_ = &prometheus::BuildGauge()
                      .Name("lidarcast_queue_depth")
                      .Help("Windows waiting for an engine")
                      .Register(*registry_)
                      .Add({});
  resident_versions_ = &prometheus::BuildGauge()
                            .Name("lidarcast_model_versions_resident")
                            .Help(
                                "Network versions loaded: serving, and superseded ones still "
                                "finishing their windows")
                            .Register(*registry_)
                            .Add({});
  model_predictions_ = &prometheus::BuildCounter()
                            .Name("lidarcast_model_predictions_total")
                            .Help("Predictions computed by each network version")
                            .Register(*registry_);
  prometheus::BuildGauge()
      .Name("lidarcast_model_info")
      .Help("The served model (value 1)")
      .Register(*registry_)
      .Add({{"model", model.model},
            {"sensor", model.sensor},
            {"device", model.device},
            {"precision", model.precision},
            {"past_frames", std::to_string(model.past_frames)},
            {"future_frames", std::to_string(model.future_frames)}})
      .Set(1);
}

std::string ServerMetrics::Serialize() const {
  std::ostringstream out;
  prometheus::TextSerializer().Serialize(out, registry_->Collect());
  return out.str();
}

void ServerMetrics::RecordRequest(const std::string& rpc, const std::string& code, double seconds) {
  prometheus::Counter* counter;
  prometheus::Histogram* latency;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto& c = request_counters_[{rpc, code}];
    if (c == nullptr) c = &requests_->Add({{"rpc", rpc}, {"code", code}});
    counter = c;
    auto& h = latency_by_rpc_[rpc];
    if (h == nullptr) h = &latency_->Add({{"rpc", rpc}}, LatencyBuckets());
    latency = h;
  }
  counter->Increment();
  latency->Observe(seconds);
}

void ServerMetrics::RecordInference(const std::string& predictor, int batch_size, double seconds) {
  prometheus::Histogram* h;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto& slot = inference_by_predictor_[predictor];
    if (slot == nullptr) slot = &inference_->Add({{"predictor", predictor}}, LatencyBuckets());
    h = slot;
  }
  h->Observe(seconds);
  batch_size_->Observe(batch_size);
}

void ServerMetrics::RecordStage(const std::string& stage, double seconds) {
  const auto it = stages_.find(stage);
  if (it != stages_.end()) it->second->Observe(seconds);
}

void ServerMetrics::RecordModelPrediction(const std::string& model, int64_t version) {
  prometheus::Counter* c;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto& slot = predictions_by_version_[{model, version}];
    if (slot == nullptr) {
      slot = &model_predictions_->Add({{"model", model}, {"version", std::to_string(version)}});
    }
    c = slot;
  }
  c->Increment();
}

void ServerMetrics::RecordGap(bool restarted, int64_t missing) {
  (restarted ? gaps_rewarmed_ : gaps_filled_)->Increment();
  if (missing > 0) missing_scans_->Increment(static_cast<double>(missing));
}

void ServerMetrics::RecordSensorMismatch(const std::string& model, const std::string& reason) {
  prometheus::Counter* c;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto& slot = mismatches_[{model, reason}];
    if (slot == nullptr) slot = &sensor_mismatch_->Add({{"model", model}, {"reason", reason}});
    c = slot;
  }
  c->Increment();
}

void ServerMetrics::RecordDropped(const std::string& reason) {
  prometheus::Counter* c;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto& slot = dropped_by_reason_[reason];
    if (slot == nullptr) slot = &dropped_->Add({{"reason", reason}});
    c = slot;
  }
  c->Increment();
}

}  // namespace lidarcast::server
