// Cancels streams whose client stopped reading: an answer whose write has not completed within
// the limit means the client's flow-control window stays closed, and every answer behind it would
// sit in the server's memory. The stream is cancelled with RESOURCE_EXHAUSTED and a message that
// says why (the trailers bypass flow control).
//
// A stream registers when it starts and marks each write's start and end (lock-free: the write
// path holds the stream's own lock). The watchdog thread only calls into gRPC for a stream under
// that stream's WriteWatch::mutex_, which the stream's OnDone takes before the call is freed.
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace lidarcast::server {

class WriteWatch {
 public:
  explicit WriteWatch(grpc::ServerContextBase* context) : context_(context) {}
  void WriteStarted(std::chrono::steady_clock::time_point now) {
    write_started_ns_.store(now.time_since_epoch().count() | 1, std::memory_order_relaxed);
  }
  void WriteDone() { write_started_ns_.store(0, std::memory_order_relaxed); }
  // From OnDone: the watchdog never touches the call afterwards.
  void Detach() ABSL_LOCKS_EXCLUDED(mutex_);
  bool detached() ABSL_LOCKS_EXCLUDED(mutex_);
  // Cancels the call if its write started before `stalled_since`; returns whether it did.
  bool CancelIfStalled(std::chrono::steady_clock::time_point stalled_since,
                       std::chrono::milliseconds limit) ABSL_LOCKS_EXCLUDED(mutex_);

 private:
  std::atomic<int64_t> write_started_ns_{0};  // 0: no write in flight
  absl::Mutex mutex_;
  grpc::ServerContextBase* context_ ABSL_GUARDED_BY(mutex_);
  bool cancelled_ ABSL_GUARDED_BY(mutex_) = false;
};

class WriteWatchdog {
 public:
  std::shared_ptr<WriteWatch> Watch(grpc::ServerContextBase* context) ABSL_LOCKS_EXCLUDED(mutex_);
  // Called periodically; returns how many streams it cancelled.
  int CancelStalled(std::chrono::steady_clock::time_point now, std::chrono::milliseconds limit)
      ABSL_LOCKS_EXCLUDED(mutex_);
  size_t watched() ABSL_LOCKS_EXCLUDED(mutex_);

 private:
  absl::Mutex mutex_;
  std::vector<std::shared_ptr<WriteWatch>> watches_ ABSL_GUARDED_BY(mutex_);
};

}  // namespace lidarcast::server
