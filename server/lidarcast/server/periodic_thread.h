// A thread that calls a function every period until the object is destroyed; in the background
// (background_thread.h) where asked.
#pragma once

#include <chrono>
#include <functional>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace lidarcast::server {

class PeriodicThread {
 public:
  enum class Priority { kNormal, kBackground };
  PeriodicThread(std::chrono::milliseconds period, std::function<void()> tick,
                 Priority priority = Priority::kNormal);
  ~PeriodicThread();  // stops after the tick in progress, if any
  PeriodicThread(const PeriodicThread&) = delete;
  PeriodicThread& operator=(const PeriodicThread&) = delete;

 private:
  void Run();

  const std::chrono::milliseconds period_;
  const Priority priority_;
  const std::function<void()> tick_;
  absl::Mutex mutex_;
  bool stop_ ABSL_GUARDED_BY(mutex_) = false;
  std::thread thread_;  // last: starts once the members above exist
};

}  // namespace lidarcast::server
