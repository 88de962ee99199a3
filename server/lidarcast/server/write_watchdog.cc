#include "lidarcast/server/write_watchdog.h"

#include <grpc/grpc.h>

#include <algorithm>
#include <string>

#include "absl/strings/str_cat.h"

namespace lidarcast::server {

void WriteWatch::Detach() {
  absl::MutexLock lock(&mutex_);
  context_ = nullptr;
}

bool WriteWatch::detached() {
  absl::MutexLock lock(&mutex_);
  return context_ == nullptr;
}

bool WriteWatch::CancelIfStalled(std::chrono::steady_clock::time_point stalled_since,
                                 std::chrono::milliseconds limit) {
  const int64_t started = write_started_ns_.load(std::memory_order_relaxed);
  if (started == 0 || started > stalled_since.time_since_epoch().count()) return false;
  absl::MutexLock lock(&mutex_);
  if (context_ == nullptr || cancelled_) return false;
  cancelled_ = true;
  // grpc::ServerContext::TryCancel would say only CANCELLED; the core call carries a reason.
  const std::string reason = absl::StrCat(
      "the client read no answer for ", limit.count(),
      " ms while one was waiting to be written: the stream is cancelled (read the answers, or "
      "open fewer streams)");
  grpc_call_cancel_with_status(context_->c_call(), GRPC_STATUS_RESOURCE_EXHAUSTED, reason.c_str(),
                               nullptr);
  return true;
}

std::shared_ptr<WriteWatch> WriteWatchdog::Watch(grpc::ServerContextBase* context) {
  auto watch = std::make_shared<WriteWatch>(context);
  absl::MutexLock lock(&mutex_);
  watches_.push_back(watch);
  return watch;
}

int WriteWatchdog::CancelStalled(std::chrono::steady_clock::time_point now,
                                 std::chrono::milliseconds limit) {
  std::vector<std::shared_ptr<WriteWatch>> watches;
  {
    absl::MutexLock lock(&mutex_);
    watches_.erase(
        std::remove_if(watches_.begin(), watches_.end(),
                       [](const std::shared_ptr<WriteWatch>& w) { return w->detached(); }),
        watches_.end());
    watches = watches_;
  }
  int cancelled = 0;
  for (const std::shared_ptr<WriteWatch>& watch : watches) {
    if (watch->CancelIfStalled(now - limit, limit)) ++cancelled;
  }
  return cancelled;
}

size_t WriteWatchdog::watched() {
  absl::MutexLock lock(&mutex_);
  return watches_.size();
}

}  // namespace lidarcast::server
