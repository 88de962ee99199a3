#include "lidarcast/server/batcher.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/predict/engine_predictor.h"
#include "lidarcast/server/structured_log.h"

namespace lidarcast::server {
namespace {

double SecondsBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

BatchFunction NetworkBatches(const EnginePredictor* network) {
  return [network](const std::vector<const PredictorInput*>& inputs) {
    return network->PredictBatch(inputs);
  };
}

BatchFunction OneWindowAtATime(const Predictor* predictor) {
  return [predictor](const std::vector<const PredictorInput*>& inputs)
             -> absl::StatusOr<std::vector<PredictorOutput>> {
    std::vector<PredictorOutput> out;
    out.reserve(inputs.size());
    for (const PredictorInput* input : inputs) {
      LIDARCAST_ASSIGN_OR_RETURN(PredictorOutput o, predictor->Predict(*input));
      out.push_back(std::move(o));
    }
    return out;
  };
}

Batcher::Batcher(BatcherOptions options, ServerMetrics* metrics)
    : options_(options), metrics_(metrics) {
  for (int i = 0; i < std::max(1, options_.workers); ++i) {
    workers_.emplace_back([this] { WorkerLoop(); });
  }
}

Batcher::~Batcher() { Stop(); }

absl::Status Batcher::AddQueue(const std::string& predictor, BatchFunction compute,
                               QueueOptions options) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (queues_.count(predictor) > 0) {
    return absl::AlreadyExistsError(absl::StrCat("a queue for '", predictor, "' exists"));
  }
  options.max_batch_size = std::max(1, options.max_batch_size);
  queues_[predictor] = Queue{std::move(compute), options, {}};
  return absl::OkStatus();
}

absl::Status Batcher::RemoveQueue(const std::string& predictor) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto queue = queues_.find(predictor);
  if (queue == queues_.end()) {
    return absl::NotFoundError(absl::StrCat("no queue for '", predictor, "'"));
  }
  if (!queue->second.items.empty() || queue->second.busy > 0) {
    return absl::FailedPreconditionError(
        absl::StrCat("the queue for '", predictor, "' has windows queued or computing"));
  }
  queues_.erase(queue);
  return absl::OkStatus();
}

bool Batcher::Serves(const std::string& predictor) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return queues_.count(predictor) > 0;
}

absl::Status Batcher::Submit(std::shared_ptr<WorkItem> item) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) return absl::UnavailableError("the server is shutting down");
    auto queue = queues_.find(item->predictor);
    if (queue == queues_.end()) {
      return absl::InvalidArgumentError(
          absl::StrCat("this server has no predictor '", item->predictor, "'"));
    }
    if (queued_ >= options_.max_queue_size) {
      if (metrics_) metrics_->RecordDropped("queue_full");
      return absl::ResourceExhaustedError(absl::StrCat(
          "the prediction queue is full (", options_.max_queue_size, " windows); retry later"));
    }
    queue->second.items.push_back(std::move(item));
    ++queued_;
    if (metrics_) metrics_->SetQueueDepth(queued_);
  }
  cv_.notify_all();
  return absl::OkStatus();
}

bool Batcher::Withdraw(const std::shared_ptr<WorkItem>& item) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto queue = queues_.find(item->predictor);
  if (queue != queues_.end()) {
    auto& items = queue->second.items;
    auto it = std::find(items.begin(), items.end(), item);
    if (it != items.end()) {
      items.erase(it);
      --queued_;
      if (metrics_) metrics_->SetQueueDepth(queued_);
      return true;
    }
  }
  for (std::vector<std::shared_ptr<WorkItem>>* batch : forming_) {
    auto in_batch = std::find(batch->begin(), batch->end(), item);
    if (in_batch != batch->end()) {
      batch->erase(in_batch);
      return true;
    }
  }
  return false;
}

void Batcher::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_ && workers_.empty()) return;
    stopping_ = true;
  }
  cv_.notify_all();
  for (auto& w : workers_) w.join();
  workers_.clear();
}

int Batcher::queue_depth() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return queued_;
}

void Batcher::WorkerLoop() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    cv_.wait(lock, [this] { return stopping_ || queued_ > 0; });
    if (queued_ == 0) return;  // stopping with nothing left
    Queue* queue = nullptr;
    std::vector<std::shared_ptr<WorkItem>> batch = TakeBatch(lock, &queue);
    if (metrics_) metrics_->SetQueueDepth(queued_);
    lock.unlock();
    // The queue stays while busy (RemoveQueue waits for it), so its function can run unlocked.
    if (!batch.empty()) Run(queue->compute, std::move(batch));
    lock.lock();
    if (queue != nullptr) --queue->busy;
  }
}

bool Batcher::NextFairLocked(Queue* only, Queue** queue, Item* item) {
  bool found = false;
  uint64_t pick_served = 0;
  for (auto& [name, q] : queues_) {
    if (only != nullptr && &q != only) continue;
    for (auto it = q.items.begin(); it != q.items.end(); ++it) {
      auto served = last_served_.find((*it)->sensor_id);
      const uint64_t when = served == last_served_.end() ? 0 : served->second;
      // Strict: the oldest among equals within a queue; across queues, the older submission.
      if (!found || when < pick_served ||
          (when == pick_served && (*it)->submitted < (**item)->submitted)) {
        found = true;
        *queue = &q;
        *item = it;
        pick_served = when;
      }
      if (when == 0) break;  // never served: nothing later in this queue comes before it
    }
  }
  return found;
}

void Batcher::MarkServedLocked(const std::string& sensor_id) {
  // Forgetting everything now and then bounds the map; the order starts over fairly.
  if (last_served_.size() > 4096) last_served_.clear();
  last_served_[sensor_id] = ++tick_;
}

// Takes the next window round-robin; windows of a queue that batches wait up to its
// max_queue_delay (from the first one's submission) for more of its windows to join them. While
// it waits, the forming batch is visible to Withdraw.
std::vector<std::shared_ptr<WorkItem>> Batcher::TakeBatch(std::unique_lock<std::mutex>& lock,
                                                          Queue** taken) {
  Queue* queue = nullptr;
  Item first;
  *taken = nullptr;
  if (!NextFairLocked(nullptr, &queue, &first)) return {};
  ++queue->busy;
  *taken = queue;
  std::vector<std::shared_ptr<WorkItem>> batch = {*first};
  queue->items.erase(first);
  --queued_;
  MarkServedLocked(batch[0]->sensor_id);
  if (queue->options.max_batch_size <= 1) return batch;
  const Clock::time_point until =
      batch[0]->submitted + std::chrono::microseconds(queue->options.max_queue_delay_us);
  forming_.push_back(&batch);
  while (true) {
    CollectLocked(*queue, &batch);
    if (static_cast<int>(batch.size()) >= queue->options.max_batch_size || stopping_ ||
        options_.time->Now() >= until) {
      break;
    }
    // Waits for the time left by the time source (a manual one in tests moves only when told).
    cv_.wait_for(lock, until - options_.time->Now());
  }
  forming_.erase(std::find(forming_.begin(), forming_.end(), &batch));
  return batch;
}

void Batcher::CollectLocked(Queue& queue, std::vector<std::shared_ptr<WorkItem>>* batch) {
  while (static_cast<int>(batch->size()) < queue.options.max_batch_size) {
    Queue* from = nullptr;
    Item next;
    if (!NextFairLocked(&queue, &from, &next)) return;
    batch->push_back(*next);
    MarkServedLocked((*next)->sensor_id);
    queue.items.erase(next);
    --queued_;
  }
}

std::vector<std::shared_ptr<WorkItem>> Batcher::DropStale(
    std::vector<std::shared_ptr<WorkItem>> batch) {
  const Clock::time_point now = options_.time->Now();
  std::vector<std::shared_ptr<WorkItem>> live;
  for (auto& item : batch) {
    if (item->cancelled && item->cancelled()) {
      if (metrics_) metrics_->RecordDropped("cancelled");
      Deliver(*item, absl::CancelledError("the caller cancelled the request"));
    } else if (now > item->deadline) {
      if (metrics_) metrics_->RecordDropped("expired");
      Deliver(*item, absl::DeadlineExceededError(absl::StrCat(
                         "the deadline passed after ", SecondsBetween(item->submitted, now) * 1e3,
                         " ms in the queue, before the window was computed")));
    } else {
      live.push_back(std::move(item));
    }
  }
  return live;
}

void Batcher::Run(const BatchFunction& compute, std::vector<std::shared_ptr<WorkItem>> batch) {
  batch = DropStale(std::move(batch));
  if (batch.empty()) return;
  const Clock::time_point start = options_.time->Now();
  const int size = static_cast<int>(batch.size());
  std::vector<absl::StatusOr<PredictorOutput>> results;
  results.reserve(size);
  absl::StatusOr<std::vector<PredictorOutput>> outputs = Compute(compute, batch);
  if (outputs.ok()) {
    for (PredictorOutput& o : *outputs) results.emplace_back(std::move(o));
  } else if (size == 1) {
    results.emplace_back(outputs.status());
  } else {
    // One window's failure fails only that window: the batch's windows are computed one by one.
    for (const auto& item : batch) {
      absl::StatusOr<std::vector<PredictorOutput>> one = Compute(compute, {item});
      if (one.ok()) {
        results.emplace_back(std::move(one->front()));
      } else {
        results.emplace_back(one.status());
      }
    }
  }
  const double inference = SecondsBetween(start, options_.time->Now());
  if (metrics_) metrics_->RecordInference(batch[0]->predictor, size, inference);
  for (int i = 0; i < size; ++i) {
    WorkItem& item = *batch[i];
    const double queued = SecondsBetween(item.submitted, start);
    if (metrics_) metrics_->RecordQueueWait(queued);
    if (!results[i].ok()) {
      Deliver(item, results[i].status());
      continue;
    }
    WorkResult result;
    result.output = std::move(*results[i]);
    result.queue_seconds = queued;
    result.inference_seconds = inference;
    result.batch_size = size;
    Deliver(item, std::move(result));
  }
}

void Batcher::Deliver(WorkItem& item, absl::StatusOr<WorkResult> result) {
  try {
    item.done(std::move(result));
  } catch (const std::exception& e) {
    // The answer could not be built (out of memory while encoding it, say): the caller still
    // gets one answer, an error.
    LogEvent(LogLevel::kError, "answer_failed", {{"error", e.what()}});
    try {
      item.done(absl::InternalError(absl::StrCat("the answer could not be built: ", e.what())));
    } catch (const std::exception&) {
      LogEvent(LogLevel::kError, "answer_lost", {{"error", e.what()}});
    }
  }
}

absl::StatusOr<std::vector<PredictorOutput>> Batcher::Compute(
    const BatchFunction& compute, const std::vector<std::shared_ptr<WorkItem>>& batch) {
  std::vector<const PredictorInput*> inputs;
  inputs.reserve(batch.size());
  for (const auto& item : batch) inputs.push_back(&item->input);
  try {
    absl::StatusOr<std::vector<PredictorOutput>> out = compute(inputs);
    if (out.ok() && out->size() != batch.size()) {
      return absl::InternalError(absl::StrCat("the predictor answered ", out->size(),
                                              " windows of a batch of ", batch.size()));
    }
    return out;
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("prediction failed: ", e.what()));
  }
}

}  // namespace lidarcast::server
