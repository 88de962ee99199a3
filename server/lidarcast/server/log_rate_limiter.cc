#include "lidarcast/server/log_rate_limiter.h"

#include <algorithm>

namespace lidarcast::server {

LogRateLimiter::LogRateLimiter(double per_second, double burst)
    : per_second_(per_second),
      burst_(burst),
      tokens_(burst),
      refilled_(std::chrono::steady_clock::now()) {}

bool LogRateLimiter::Allow(int64_t* suppressed) {
  absl::MutexLock lock(&mutex_);
  const auto now = std::chrono::steady_clock::now();
  tokens_ = std::min(
      burst_, tokens_ + per_second_ * std::chrono::duration<double>(now - refilled_).count());
  refilled_ = now;
  if (tokens_ < 1.0) {
    ++suppressed_;
    return false;
  }
  tokens_ -= 1.0;
  *suppressed = suppressed_;
  suppressed_ = 0;
  return true;
}

}  // namespace lidarcast::server
