// What lidarcast-ros counts and how it reports it on /diagnostics: scans in, sent, dropped and
// refused, answers, latency (scan received to prediction published) over the last report
// period, the connection's state and its reconnects. Thread-safe.
#pragma once

#include <diagnostic_msgs/DiagnosticStatus.h>

#include <cstdint>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace lidarcast::ros_node {

enum class Connection { kConnecting, kUp, kDown };
const char* ConnectionName(Connection c);

struct NodeCounters {
  int64_t scans_received = 0;
  int64_t scans_refused = 0;  // malformed, or another frame than the sensor's
  int64_t scans_dropped = 0;  // pushed out by newer scans, or unsent while the server was gone
  int64_t scans_sent = 0;
  int64_t predictions = 0;
  int64_t warming_up = 0;
  int64_t superseded = 0;          // answered ABORTED: a newer window of the sensor won
  int64_t errors = 0;              // other error answers, and scans the stream lost
  int64_t reconnects = 0;          // back up after being down
  int64_t window_restarts = 0;     // time jumped back
  int64_t scans_without_pose = 0;  // pose_source set, but no pose at the scan's stamp
  int in_flight = 0;
  int pending = 0;
};

// Latencies of one report period: mean, p50, p95 and max in milliseconds.
struct LatencySummary {
  int count = 0;
  double mean_ms = 0, p50_ms = 0, p95_ms = 0, max_ms = 0;
};
LatencySummary Summarize(std::vector<double> latencies_ms);

class NodeStats {
 public:
  // `edit` changes the counters under the lock.
  template <typename Edit>
  void Update(Edit edit) {
    absl::MutexLock lock(&mutex_);
    edit(counters_);
  }
  void AddLatency(double ms);
  // Returns true when the state changed (the caller logs that once).
  bool SetConnection(Connection c, const std::string& detail);

  NodeCounters counters() const;
  Connection connection() const;
  // The status for /diagnostics; starts a new latency period.
  diagnostic_msgs::DiagnosticStatus TakeReport(const std::string& name, const std::string& sensor);

 private:
  static constexpr size_t kMaxLatencies = 10000;
  mutable absl::Mutex mutex_;
  NodeCounters counters_ ABSL_GUARDED_BY(mutex_);
  NodeCounters last_report_ ABSL_GUARDED_BY(mutex_);
  std::vector<double> latencies_ms_ ABSL_GUARDED_BY(mutex_);
  Connection connection_ ABSL_GUARDED_BY(mutex_) = Connection::kConnecting;
  std::string connection_detail_ ABSL_GUARDED_BY(mutex_);
};

}  // namespace lidarcast::ros_node
