#include "lidarcast/server/periodic_thread.h"

#include "absl/time/time.h"
#include "lidarcast/base/background_thread.h"

namespace lidarcast::server {

PeriodicThread::PeriodicThread(std::chrono::milliseconds period, std::function<void()> tick,
                               Priority priority)
    : period_(period), priority_(priority), tick_(std::move(tick)), thread_([this] { Run(); }) {}

PeriodicThread::~PeriodicThread() {
  {
    absl::MutexLock lock(&mutex_);
    stop_ = true;
  }
  thread_.join();
}

void PeriodicThread::Run() {
  if (priority_ == Priority::kBackground) RunThisThreadInTheBackground();
  const absl::Duration period = absl::FromChrono(period_);
  while (true) {
    {
      absl::MutexLock lock(&mutex_);
      const auto stopped = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) { return stop_; };
      if (mutex_.AwaitWithTimeout(absl::Condition(&stopped), period)) return;
    }
    tick_();
  }
}

}  // namespace lidarcast::server
