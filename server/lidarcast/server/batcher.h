// The dynamic batcher: windows from all sensors queue here, one queue per predictor; workers take
// up to a queue's max_batch_size windows at once, waiting at most its max_queue_delay for a
// batch to fill.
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
#include "lidarcast/predict/predictor.h"
#include "lidarcast/server/sensor_session.h"
#include "lidarcast/server/server_metrics.h"

namespace lidarcast {
class EnginePredictor;
}  // namespace lidarcast

namespace lidarcast::server {

struct WorkResult {
  PredictorOutput output;
  double queue_seconds = 0;
  double inference_seconds = 0;
  int batch_size = 0;
};

struct WorkItem {
  std::string predictor;  // the name of its queue: a model version's or a baseline's
  std::string sensor_id;  // whose window: the batcher serves sensors round-robin
  PredictorInput input;
  Clock::time_point submitted;
  Clock::time_point deadline = Clock::time_point::max();
  std::function<bool()> cancelled;  // optional
  // Called exactly once, on a batcher thread, for every item Submit accepted and that was not
  // withdrawn.
  std::function<void(absl::StatusOr<WorkResult>)> done;
};

// What a predictor's queue computes: its windows of one batch, in order.
using BatchFunction = std::function<absl::StatusOr<std::vector<PredictorOutput>>(
    const std::vector<const PredictorInput*>&)>;

// A network's batches (EnginePredictor::PredictBatch), and a predictor that takes one window at a
// time (the baselines) applied to each window of a batch in turn. The predictor must outlive the
// batcher.
BatchFunction NetworkBatches(const EnginePredictor* network);
BatchFunction OneWindowAtATime(const Predictor* predictor);

struct QueueOptions {
  int max_batch_size = 1;
  // 0: a batch is whatever is queued when an engine frees up (no added latency when idle).
  int max_queue_delay_us = 0;
};

struct BatcherOptions {
  // For the network's queue (ServiceState adds it with these).
  int max_batch_size = 8;
  int max_queue_delay_us = 0;
  int max_queue_size = 64;                 // windows queued in all queues together
  int workers = 1;                         // engine instances working the queues at once
  const TimeSource* time = &SteadyTime();  // deadlines and batch forming
};

// One queue per predictor, each with its own batch function and batch options (as TensorFlow
// Serving's SharedBatchScheduler::AddQueue), served by shared workers.
class Batcher {
 public:
  Batcher(BatcherOptions options, ServerMetrics* metrics);
  ~Batcher();

  // A queue for the windows of `predictor`; a name already added is refused.
  absl::Status AddQueue(const std::string& predictor, BatchFunction compute, QueueOptions options);
  // Removes an empty queue none of whose batches is forming or computing (FAILED_PRECONDITION
  // otherwise, NOT_FOUND without it): a model version's, once it is unloaded.
  absl::Status RemoveQueue(const std::string& predictor);
  bool Serves(const std::string& predictor) const;
  // Queues the item in its predictor's queue; RESOURCE_EXHAUSTED when the queues are full,
  // INVALID_ARGUMENT for a predictor without a queue, UNAVAILABLE once stopping. On an error the
  // item's `done` is not called.
  absl::Status Submit(std::shared_ptr<WorkItem> item);
  // Takes back an item that is queued or in a batch still filling (its `done` will not be
  // called); false once its computation has started or it was answered.
  bool Withdraw(const std::shared_ptr<WorkItem>& item);
  // Stops accepting, finishes everything queued and joins the workers.
  void Stop();
  int queue_depth() const;

 private:
  struct Queue {
    BatchFunction compute;
    QueueOptions options;
    std::deque<std::shared_ptr<WorkItem>> items;
    int busy = 0;  // batches of it forming or computing (a worker holds the queue)
  };
  using Item = std::deque<std::shared_ptr<WorkItem>>::iterator;

  void WorkerLoop();
  // The next batch and its queue (whose busy count it raised; null when there was none).
  std::vector<std::shared_ptr<WorkItem>> TakeBatch(std::unique_lock<std::mutex>& lock,
                                                   Queue** queue);
  void CollectLocked(Queue& queue, std::vector<std::shared_ptr<WorkItem>>* batch);
  // The window of `queue` (of any queue when null) to serve next: the oldest of the sensor served
  // least recently; false when there is none.
  bool NextFairLocked(Queue* only, Queue** queue, Item* item);
  void MarkServedLocked(const std::string& sensor_id);
  std::vector<std::shared_ptr<WorkItem>> DropStale(std::vector<std::shared_ptr<WorkItem>> batch);
  void Run(const BatchFunction& compute, std::vector<std::shared_ptr<WorkItem>> batch);
  // Calls the item's `done`; an exception from it becomes one error answer, never a terminate.
  static void Deliver(WorkItem& item, absl::StatusOr<WorkResult> result);
  static absl::StatusOr<std::vector<PredictorOutput>> Compute(
      const BatchFunction& compute, const std::vector<std::shared_ptr<WorkItem>>& batch);

  const BatcherOptions options_;
  ServerMetrics* metrics_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  // std::map: a queue's address stays put while workers hold it.
  std::map<std::string, Queue> queues_;
  int queued_ = 0;  // items in all queues
  // Batches that workers are still filling (their windows can still be withdrawn).
  std::vector<std::vector<std::shared_ptr<WorkItem>>*> forming_;
  bool stopping_ = false;
  // When each sensor was last served (a tick that grows by one a window), for the round-robin.
  std::map<std::string, uint64_t> last_served_;
  uint64_t tick_ = 0;
  std::vector<std::thread> workers_;
};

}  // namespace lidarcast::server
