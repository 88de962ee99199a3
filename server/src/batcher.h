// The dynamic batcher: windows from all sensors queue here; engine workers take up to
// max_batch_size network windows at once, waiting at most max_queue_delay for a batch to fill.
// Sensors are served round-robin: each pick is the oldest window of the sensor served least
// recently, so a sensor that floods the queue delays the others by at most one window each.
// The queue is bounded and refuses at once when full. Work whose deadline has passed or whose
// caller went away is answered before compute and never run.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/engine_predictor.h"
#include "lidarcast/predictor.h"
#include "sensor_session.h"
#include "server_metrics.h"

namespace lidarcast::server {

struct WorkResult {
  PredictorOutput output;
  double queue_seconds = 0;
  double inference_seconds = 0;
  int batch_size = 0;
};

struct WorkItem {
  std::string predictor;  // "tcnet" or a baseline's name
  std::string sensor_id;  // whose window: the batcher serves sensors round-robin
  PredictorInput input;
  Clock::time_point submitted;
  Clock::time_point deadline = Clock::time_point::max();
  std::function<bool()> cancelled;  // optional
  // Called exactly once, on a batcher thread, for every item Submit accepted and that was not
  // withdrawn.
  std::function<void(absl::StatusOr<WorkResult>)> done;
};

struct BatcherOptions {
  int max_batch_size = 8;
  // 0: a batch is whatever is queued when an engine frees up (no added latency when idle).
  int max_queue_delay_us = 0;
  int max_queue_size = 64;
  int workers = 1;  // engine instances working the queue at once
};

class Batcher {
 public:
  // `tcnet` may be null (a server of baselines only); `baselines` are keyed by their names.
  Batcher(BatcherOptions options, const EnginePredictor* tcnet,
          std::map<std::string, std::unique_ptr<Predictor>> baselines, ServerMetrics* metrics);
  ~Batcher();

  bool Serves(const std::string& predictor) const;
  // Queues the item; RESOURCE_EXHAUSTED when the queue is full, UNAVAILABLE once stopping. On an
  // error the item's `done` is not called.
  absl::Status Submit(std::shared_ptr<WorkItem> item);
  // Takes back an item that is queued or in a batch still filling (its `done` will not be
  // called); false once its computation has started or it was answered.
  bool Withdraw(const std::shared_ptr<WorkItem>& item);
  // Stops accepting, finishes everything queued and joins the workers.
  void Stop();
  int queue_depth() const;

 private:
  void WorkerLoop();
  std::vector<std::shared_ptr<WorkItem>> TakeBatch(std::unique_lock<std::mutex>& lock);
  void CollectNetworkItems(std::vector<std::shared_ptr<WorkItem>>* batch);
  // The queued window to serve next (the queue must not be empty); network windows only when
  // `network_only`, then possibly none (end()).
  std::deque<std::shared_ptr<WorkItem>>::iterator NextFairLocked(bool network_only);
  void MarkServedLocked(const std::string& sensor_id);
  std::vector<std::shared_ptr<WorkItem>> DropStale(std::vector<std::shared_ptr<WorkItem>> batch);
  void Run(std::vector<std::shared_ptr<WorkItem>> batch);
  // Calls the item's `done`; an exception from it becomes one error answer, never a terminate.
  static void Deliver(WorkItem& item, absl::StatusOr<WorkResult> result);
  absl::StatusOr<std::vector<PredictorOutput>> Compute(
      const std::vector<std::shared_ptr<WorkItem>>& batch);
  absl::StatusOr<std::vector<PredictorOutput>> ComputeUnguarded(
      const std::vector<std::shared_ptr<WorkItem>>& batch);

  const BatcherOptions options_;
  const EnginePredictor* tcnet_;
  std::map<std::string, std::unique_ptr<Predictor>> baselines_;
  ServerMetrics* metrics_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::shared_ptr<WorkItem>> queue_;
  // Batches that workers are still filling (their windows can still be withdrawn).
  std::vector<std::vector<std::shared_ptr<WorkItem>>*> forming_;
  bool stopping_ = false;
  // When each sensor was last served (a tick that grows by one a window), for the round-robin.
  std::map<std::string, uint64_t> last_served_;
  uint64_t tick_ = 0;
  std::vector<std::thread> workers_;
};

}  // namespace lidarcast::server
