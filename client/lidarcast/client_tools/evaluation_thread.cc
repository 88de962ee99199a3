#include "lidarcast/client_tools/evaluation_thread.h"

#include <utility>

namespace lidarcast::client {

EvaluationThread::EvaluationThread(std::function<void(const StreamAnswer&)> evaluate)
    : evaluate_(std::move(evaluate)), thread_([this] { Loop(); }) {}

EvaluationThread::~EvaluationThread() { Finish(); }

void EvaluationThread::Push(const StreamAnswer& answer) {
  absl::MutexLock lock(&mutex_);
  queue_.push_back(answer);
}

void EvaluationThread::Finish() {
  {
    absl::MutexLock lock(&mutex_);
    done_ = true;
  }
  if (thread_.joinable()) thread_.join();
}

bool EvaluationThread::ReadyLocked() const { return done_ || !queue_.empty(); }

void EvaluationThread::Loop() {
  while (true) {
    StreamAnswer a;
    {
      absl::MutexLock lock(&mutex_);
      mutex_.Await(absl::Condition(this, &EvaluationThread::ReadyLocked));
      if (queue_.empty()) return;
      a = std::move(queue_.front());
      queue_.pop_front();
    }
    evaluate_(a);
  }
}

}  // namespace lidarcast::client
