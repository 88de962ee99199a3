// A token bucket for log lines that clients can cause at will (a session opened and closed per
// call): at most `burst` lines at once and `per_second` on average; the lines held back are
// counted and reported with the next one let through.
#pragma once

#include <chrono>
#include <cstdint>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace lidarcast::server {

class LogRateLimiter {
 public:
  LogRateLimiter(double per_second, double burst);

  // Whether to log now; when so, *suppressed receives the lines held back since the last one.
  bool Allow(int64_t* suppressed);

 private:
  const double per_second_;
  const double burst_;
  absl::Mutex mutex_;
  double tokens_ ABSL_GUARDED_BY(mutex_);
  std::chrono::steady_clock::time_point refilled_ ABSL_GUARDED_BY(mutex_);
  int64_t suppressed_ ABSL_GUARDED_BY(mutex_) = 0;
};

}  // namespace lidarcast::server
