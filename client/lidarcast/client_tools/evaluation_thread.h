// A thread that evaluates a stream's answers in order, so that the stream's reader only queues
// them (and their receive times are not held up by the Chamfer distances and files).
#pragma once

#include <deque>
#include <functional>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "lidarcast/client/sensor_stream.h"

namespace lidarcast::client {

class EvaluationThread {
 public:
  explicit EvaluationThread(std::function<void(const StreamAnswer&)> evaluate);
  ~EvaluationThread();
  EvaluationThread(const EvaluationThread&) = delete;
  EvaluationThread& operator=(const EvaluationThread&) = delete;

  void Push(const StreamAnswer& answer);
  // Evaluates what is queued and ends the thread.
  void Finish();

 private:
  void Loop();
  bool ReadyLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);

  const std::function<void(const StreamAnswer&)> evaluate_;
  absl::Mutex mutex_;
  std::deque<StreamAnswer> queue_ ABSL_GUARDED_BY(mutex_);
  bool done_ ABSL_GUARDED_BY(mutex_) = false;
  std::thread thread_;  // last: it starts once the rest is built
};

}  // namespace lidarcast::client
