// The running counts of one load-test run: the scans sent, dropped and abandoned, and every
// answer the senders record (predictions, warm-ups, errors, the late ones), with one sample per
// answer for the HTML report. Thread-safe: the senders and their streams' readers share one.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "lidarcast/client_tools/loadtest_report.h"
#include "lidarcast/v1/lidarcast.pb.h"

namespace lidarcast::client {

struct SensorCounts {
  int64_t predictions = 0, errors = 0, warming = 0;
  // After the first prediction: answers in a row that were not predictions (a recovery).
  int64_t gap = 0, longest_gap = 0;
  int reconnects = 0;  // streams re-opened by the client library
};

// What a tally holds.
struct LoadCounts {
  int64_t sent = 0, answered = 0, predictions = 0, warming = 0, late = 0;
  int64_t abandoned = 0, disconnects = 0;  // scans on streams the client dropped on purpose
  // --drop_rate: scans never sent; predictions from complete windows and from filled ones;
  // warm-ups of a window that restarted after a gap.
  int64_t dropped = 0, predictions_full = 0, predictions_filled = 0, rewarms = 0;
  std::map<std::string, int64_t> errors;  // by status code name
  std::string answered_by;                // the answers' predictor (NAME/VERSION for a model)
  int64_t sensor_mismatch = 0;            // answers flagged unlike the model's sensor
  std::vector<double> latency;            // seconds, of predictions scheduled after the warm-up
  std::vector<LoadSample> samples;        // every answer
  int64_t measured_predictions = 0;
  std::vector<SensorCounts> sensors;
};

class LoadTally {
 public:
  using Clock = std::chrono::steady_clock;

  // Samples' times count from `start`; predictions of scans scheduled from `measure_from` on
  // count for the latency, and are late beyond `budget_s`.
  LoadTally(int sensors, Clock::time_point start, Clock::time_point measure_from, double budget_s);

  // The answer to the scan sensor `sensor` was to send at `scheduled`.
  void RecordAnswer(int sensor, const v1::StreamPredictResponse& response,
                    Clock::time_point scheduled, Clock::time_point received);
  void CountSent();
  void CountDropped();
  // A call that failed before any scan went (a stream that could not be opened).
  void CountError(const std::string& code_name);
  // A stream dropped on purpose with `abandoned` answers still due.
  void CountDisconnect(int64_t abandoned);
  void SetReconnects(int sensor, int reconnects);

  struct Progress {
    int64_t sent = 0, answered = 0, predictions = 0, late = 0;
  };
  Progress progress() const;
  // The counts, the samples moved out.
  LoadCounts Take();

 private:
  const Clock::time_point start_, measure_from_;
  const double budget_s_;
  mutable absl::Mutex mutex_;
  LoadCounts counts_ ABSL_GUARDED_BY(mutex_);
};

}  // namespace lidarcast::client
