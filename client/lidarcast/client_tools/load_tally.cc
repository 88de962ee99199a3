#include "lidarcast/client_tools/load_tally.h"

#include <algorithm>
#include <utility>

#include "lidarcast/rpc/grpc_status.h"

namespace lidarcast::client {

LoadTally::LoadTally(int sensors, Clock::time_point start, Clock::time_point measure_from,
                     double budget_s)
    : start_(start), measure_from_(measure_from), budget_s_(budget_s) {
  counts_.sensors.resize(sensors);
}

void LoadTally::RecordAnswer(int sensor, const v1::StreamPredictResponse& r,
                             Clock::time_point scheduled, Clock::time_point received) {
  absl::MutexLock lock(&mutex_);
  LoadCounts& t = counts_;
  ++t.answered;
  SensorCounts& st = t.sensors[sensor];
  t.samples.push_back({sensor, std::chrono::duration<double>(scheduled - start_).count(),
                       1e3 * std::chrono::duration<double>(received - scheduled).count(),
                       r.has_prediction()   ? "prediction"
                       : r.has_warming_up() ? "warming_up"
                       : r.has_error()      ? rpc::StatusCodeName(r.error().code())
                                            : "empty"});
  if (!r.has_prediction()) {
    if (st.predictions > 0) st.longest_gap = std::max(st.longest_gap, ++st.gap);
  }
  if (r.has_warming_up()) {
    ++t.warming;
    ++st.warming;
    if (!r.warming_up().gap().empty()) ++t.rewarms;
    return;
  }
  if (r.has_error()) {
    ++t.errors[rpc::StatusCodeName(r.error().code())];
    ++st.errors;
    return;
  }
  ++t.predictions;
  ++st.predictions;
  ++(r.prediction().filled_inputs() > 0 ? t.predictions_filled : t.predictions_full);
  if (t.answered_by.empty()) t.answered_by = r.prediction().predictor();
  if (r.prediction().sensor_mismatch_size() > 0) ++t.sensor_mismatch;
  st.gap = 0;
  if (scheduled < measure_from_) return;
  const double latency = std::chrono::duration<double>(received - scheduled).count();
  t.latency.push_back(latency);
  ++t.measured_predictions;
  if (latency > budget_s_) ++t.late;
}

void LoadTally::CountSent() {
  absl::MutexLock lock(&mutex_);
  ++counts_.sent;
}

void LoadTally::CountDropped() {
  absl::MutexLock lock(&mutex_);
  ++counts_.dropped;
}

void LoadTally::CountError(const std::string& code_name) {
  absl::MutexLock lock(&mutex_);
  ++counts_.errors[code_name];
}

void LoadTally::CountDisconnect(int64_t abandoned) {
  absl::MutexLock lock(&mutex_);
  counts_.abandoned += abandoned;
  ++counts_.disconnects;
}

void LoadTally::SetReconnects(int sensor, int reconnects) {
  absl::MutexLock lock(&mutex_);
  counts_.sensors[sensor].reconnects = reconnects;
}

LoadTally::Progress LoadTally::progress() const {
  absl::MutexLock lock(&mutex_);
  return {counts_.sent, counts_.answered, counts_.predictions, counts_.late};
}

LoadCounts LoadTally::Take() {
  absl::MutexLock lock(&mutex_);
  std::vector<LoadSample> samples = std::move(counts_.samples);
  counts_.samples.clear();
  LoadCounts out = counts_;
  out.samples = std::move(samples);
  return out;
}

}  // namespace lidarcast::client
