// One JSON object per line on stderr: time, level, event and the event's fields (sensor_id
// among them), for log pipelines to index.
#pragma once

#include <initializer_list>
#include <string>
#include <utility>

namespace lidarcast::server {

enum class LogLevel { kDebug, kInfo, kWarning, kError };

void SetMinLogLevel(LogLevel level);
bool ParseLogLevel(const std::string& name, LogLevel* level);
void LogEvent(LogLevel level, const std::string& event,
              std::initializer_list<std::pair<const char*, std::string>> fields = {});

}  // namespace lidarcast::server
