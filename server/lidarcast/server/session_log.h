// Sessions opening and ending: the sessions gauge, and one log line each, rate-limited
// (--session_log_per_s) since clients open and close sessions at will.
#pragma once

#include <cstdint>
#include <string>

#include "lidarcast/server/log_rate_limiter.h"
#include "lidarcast/server/sensor_session.h"
#include "lidarcast/server/server_metrics.h"
#include "lidarcast/server/session_store.h"

namespace lidarcast::server {

class SessionLog {
 public:
  // Bursts of 5 s worth of lines.
  SessionLog(double lines_per_s, const SessionStore* sessions, ServerMetrics* metrics)
      : sessions_(sessions), metrics_(metrics), limiter_(lines_per_s, 5 * lines_per_s) {}

  void Opened(const SensorSession& session, const char* rpc);
  // Closed, expired or its stream gone; `scans`: those it accepted, when known (-1: not logged).
  void Ended(const std::string& sensor_id, const char* event, int64_t scans = -1);

 private:
  const SessionStore* const sessions_;
  ServerMetrics* const metrics_;
  LogRateLimiter limiter_;
};

}  // namespace lidarcast::server
