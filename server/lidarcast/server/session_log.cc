#include "lidarcast/server/session_log.h"

#include "lidarcast/server/structured_log.h"

namespace lidarcast::server {

void SessionLog::Opened(const SensorSession& session, const char* rpc) {
  metrics_->SetActiveSessions(sessions_->size());
  int64_t suppressed = 0;
  if (!limiter_.Allow(&suppressed)) return;
  LogEvent(LogLevel::kInfo, "session_opened",
           {{"sensor_id", session.sensor_id()},
            {"predictor", session.settings().predictor},
            {"rpc", rpc},
            {"session_lines_suppressed", std::to_string(suppressed)}});
}

void SessionLog::Ended(const std::string& sensor_id, const char* event, int64_t scans) {
  metrics_->SetActiveSessions(sessions_->size());
  int64_t suppressed = 0;
  if (!limiter_.Allow(&suppressed)) return;
  LogEvent(LogLevel::kInfo, event,
           {{"sensor_id", sensor_id},
            {"scans", scans < 0 ? std::string("unknown") : std::to_string(scans)},
            {"session_lines_suppressed", std::to_string(suppressed)}});
}

}  // namespace lidarcast::server
