#include "lidarcast/ros/node_stats.h"

#include <algorithm>
#include <numeric>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace lidarcast::ros_node {
namespace {

diagnostic_msgs::KeyValue Value(const std::string& key, const std::string& value) {
  diagnostic_msgs::KeyValue kv;
  kv.key = key;
  kv.value = value;
  return kv;
}

}  // namespace

const char* ConnectionName(Connection c) {
  switch (c) {
    case Connection::kConnecting:
      return "connecting";
    case Connection::kUp:
      return "up";
    case Connection::kDown:
      return "down";
  }
  return "?";
}

LatencySummary Summarize(std::vector<double> ms) {
  LatencySummary s;
  if (ms.empty()) return s;
  std::sort(ms.begin(), ms.end());
  const auto at = [&](double q) {
    return ms[std::min(ms.size() - 1, static_cast<size_t>(q * static_cast<double>(ms.size())))];
  };
  s.count = static_cast<int>(ms.size());
  s.mean_ms = std::accumulate(ms.begin(), ms.end(), 0.0) / static_cast<double>(ms.size());
  s.p50_ms = at(0.5);
  s.p95_ms = at(0.95);
  s.max_ms = ms.back();
  return s;
}

void NodeStats::AddLatency(double ms) {
  absl::MutexLock lock(&mutex_);
  if (latencies_ms_.size() < kMaxLatencies) latencies_ms_.push_back(ms);
}

bool NodeStats::SetConnection(Connection c, const std::string& detail) {
  absl::MutexLock lock(&mutex_);
  connection_detail_ = detail;
  if (c == connection_) return false;
  if (c == Connection::kUp && connection_ == Connection::kDown) ++counters_.reconnects;
  connection_ = c;
  return true;
}

NodeCounters NodeStats::counters() const {
  absl::MutexLock lock(&mutex_);
  return counters_;
}

Connection NodeStats::connection() const {
  absl::MutexLock lock(&mutex_);
  return connection_;
}

diagnostic_msgs::DiagnosticStatus NodeStats::TakeReport(const std::string& name,
                                                        const std::string& sensor) {
  absl::MutexLock lock(&mutex_);
  const LatencySummary latency = Summarize(std::move(latencies_ms_));
  latencies_ms_.clear();
  const NodeCounters& c = counters_;
  const int64_t dropped_now = c.scans_dropped - last_report_.scans_dropped;
  const int64_t refused_now = c.scans_refused - last_report_.scans_refused;
  last_report_ = c;

  diagnostic_msgs::DiagnosticStatus status;
  status.name = name;
  status.hardware_id = sensor;
  if (connection_ != Connection::kUp) {
    status.level = diagnostic_msgs::DiagnosticStatus::ERROR;
    status.message = absl::StrCat("server ", ConnectionName(connection_),
                                  connection_detail_.empty() ? "" : ": ", connection_detail_);
  } else if (dropped_now > 0 || refused_now > 0) {
    status.level = diagnostic_msgs::DiagnosticStatus::WARN;
    status.message = absl::StrCat(dropped_now, " scans dropped, ", refused_now,
                                  " refused since the last report");
  } else {
    status.level = diagnostic_msgs::DiagnosticStatus::OK;
    status.message = "predicting";
  }
  const auto ms = [](double v) { return absl::StrFormat("%.1f", v); };
  status.values = {
      Value("connection", ConnectionName(connection_)),
      Value("scans_received", absl::StrCat(c.scans_received)),
      Value("scans_sent", absl::StrCat(c.scans_sent)),
      Value("scans_dropped", absl::StrCat(c.scans_dropped)),
      Value("scans_refused", absl::StrCat(c.scans_refused)),
      Value("predictions", absl::StrCat(c.predictions)),
      Value("warming_up", absl::StrCat(c.warming_up)),
      Value("superseded", absl::StrCat(c.superseded)),
      Value("errors", absl::StrCat(c.errors)),
      Value("reconnects", absl::StrCat(c.reconnects)),
      Value("window_restarts", absl::StrCat(c.window_restarts)),
      Value("scans_without_pose", absl::StrCat(c.scans_without_pose)),
      Value("in_flight", absl::StrCat(c.in_flight)),
      Value("pending", absl::StrCat(c.pending)),
      Value("latency_count", absl::StrCat(latency.count)),
      Value("latency_mean_ms", ms(latency.mean_ms)),
      Value("latency_p50_ms", ms(latency.p50_ms)),
      Value("latency_p95_ms", ms(latency.p95_ms)),
      Value("latency_max_ms", ms(latency.max_ms)),
  };
  return status;
}

}  // namespace lidarcast::ros_node
