#include "batcher.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "structured_log.h"

namespace lidarcast::server {
namespace {

double SecondsBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

Batcher::Batcher(BatcherOptions options, const EnginePredictor* tcnet,
                 std::map<std::string, std::unique_ptr<Predictor>> baselines,
                 ServerMetrics* metrics)
    : options_(options), tcnet_(tcnet), baselines_(std::move(baselines)), metrics_(metrics) {
  for (int i = 0; i < std::max(1, options_.workers); ++i) {
    workers_.emplace_back([this] { WorkerLoop(); });
  }
}

Batcher::~Batcher() { Stop(); }

bool Batcher::Serves(const std::string& predictor) const {
  return (predictor == "tcnet" && tcnet_ != nullptr) || baselines_.count(predictor) > 0;
}

absl::Status Batcher::Submit(std::shared_ptr<WorkItem> item) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) return absl::UnavailableError("the server is shutting down");
    if (static_cast<int>(queue_.size()) >= options_.max_queue_size) {
      if (metrics_) metrics_->RecordDropped("queue_full");
      return absl::ResourceExhaustedError(absl::StrCat(
          "the prediction queue is full (", options_.max_queue_size, " windows); retry later"));
    }
    queue_.push_back(std::move(item));
    if (metrics_) metrics_->SetQueueDepth(queue_.size());
  }
  cv_.notify_all();
  return absl::OkStatus();
}

bool Batcher::Withdraw(const std::shared_ptr<WorkItem>& item) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = std::find(queue_.begin(), queue_.end(), item);
  if (it != queue_.end()) {
    queue_.erase(it);
    if (metrics_) metrics_->SetQueueDepth(queue_.size());
    return true;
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
  return static_cast<int>(queue_.size());
}

void Batcher::WorkerLoop() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    cv_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
    if (queue_.empty()) return;  // stopping with nothing left
    std::vector<std::shared_ptr<WorkItem>> batch = TakeBatch(lock);
    if (metrics_) metrics_->SetQueueDepth(queue_.size());
    lock.unlock();
    Run(std::move(batch));
    lock.lock();
  }
}

// Takes the oldest item; network windows wait up to max_queue_delay (from the first one's
// submission) for more network windows to join them. While it waits, the forming batch is
// visible to Withdraw.
std::deque<std::shared_ptr<WorkItem>>::iterator Batcher::NextFairLocked(bool network_only) {
  auto pick = queue_.end();
  uint64_t pick_served = 0;
  for (auto it = queue_.begin(); it != queue_.end(); ++it) {
    if (network_only && (*it)->predictor != "tcnet") continue;
    auto served = last_served_.find((*it)->sensor_id);
    const uint64_t when = served == last_served_.end() ? 0 : served->second;
    if (pick == queue_.end() || when < pick_served) {  // strict: the oldest among equals
      pick = it;
      pick_served = when;
      if (when == 0) break;  // never served: nothing comes before it
    }
  }
  return pick;
}

void Batcher::MarkServedLocked(const std::string& sensor_id) {
  // Forgetting everything now and then bounds the map; the order starts over fairly.
  if (last_served_.size() > 4096) last_served_.clear();
  last_served_[sensor_id] = ++tick_;
}

// Takes the next window round-robin; network windows wait up to max_queue_delay (from the first
// one's submission) for more network windows to join them. While it waits, the forming batch is
// visible to Withdraw.
std::vector<std::shared_ptr<WorkItem>> Batcher::TakeBatch(std::unique_lock<std::mutex>& lock) {
  auto first = NextFairLocked(/*network_only=*/false);
  std::vector<std::shared_ptr<WorkItem>> batch = {*first};
  queue_.erase(first);
  MarkServedLocked(batch[0]->sensor_id);
  if (batch[0]->predictor != "tcnet") return batch;
  const Clock::time_point until =
      batch[0]->submitted + std::chrono::microseconds(options_.max_queue_delay_us);
  forming_.push_back(&batch);
  while (true) {
    CollectNetworkItems(&batch);
    if (static_cast<int>(batch.size()) >= options_.max_batch_size || stopping_ ||
        Clock::now() >= until) {
      break;
    }
    cv_.wait_until(lock, until);
  }
  forming_.erase(std::find(forming_.begin(), forming_.end(), &batch));
  return batch;
}

void Batcher::CollectNetworkItems(std::vector<std::shared_ptr<WorkItem>>* batch) {
  while (static_cast<int>(batch->size()) < options_.max_batch_size) {
    auto next = NextFairLocked(/*network_only=*/true);
    if (next == queue_.end()) return;
    batch->push_back(*next);
    MarkServedLocked((*next)->sensor_id);
    queue_.erase(next);
  }
}

std::vector<std::shared_ptr<WorkItem>> Batcher::DropStale(
    std::vector<std::shared_ptr<WorkItem>> batch) {
  const Clock::time_point now = Clock::now();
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

void Batcher::Run(std::vector<std::shared_ptr<WorkItem>> batch) {
  batch = DropStale(std::move(batch));
  if (batch.empty()) return;
  const Clock::time_point start = Clock::now();
  const int size = static_cast<int>(batch.size());
  std::vector<absl::StatusOr<PredictorOutput>> results;
  results.reserve(size);
  absl::StatusOr<std::vector<PredictorOutput>> outputs = Compute(batch);
  if (outputs.ok()) {
    for (PredictorOutput& o : *outputs) results.emplace_back(std::move(o));
  } else if (size == 1) {
    results.emplace_back(outputs.status());
  } else {
    // One window's failure fails only that window: the batch's windows are computed one by one.
    for (const auto& item : batch) {
      absl::StatusOr<std::vector<PredictorOutput>> one = Compute({item});
      if (one.ok()) {
        results.emplace_back(std::move(one->front()));
      } else {
        results.emplace_back(one.status());
      }
    }
  }
  const double inference = SecondsBetween(start, Clock::now());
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
    const std::vector<std::shared_ptr<WorkItem>>& batch) {
  try {
    return ComputeUnguarded(batch);
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("prediction failed: ", e.what()));
  }
}

absl::StatusOr<std::vector<PredictorOutput>> Batcher::ComputeUnguarded(
    const std::vector<std::shared_ptr<WorkItem>>& batch) {
  const std::string& name = batch[0]->predictor;
  if (name == "tcnet") {
    if (tcnet_ == nullptr) return absl::UnimplementedError("this server has no network loaded");
    std::vector<const PredictorInput*> inputs;
    inputs.reserve(batch.size());
    for (const auto& item : batch) inputs.push_back(&item->input);
    return tcnet_->PredictBatch(inputs);
  }
  auto it = baselines_.find(name);
  if (it == baselines_.end()) {
    return absl::InvalidArgumentError(absl::StrCat("unknown predictor '", name, "'"));
  }
  std::vector<PredictorOutput> out;
  for (const auto& item : batch) {
    absl::StatusOr<PredictorOutput> o = it->second->Predict(item->input);
    if (!o.ok()) return o.status();
    out.push_back(std::move(*o));
  }
  return out;
}

}  // namespace lidarcast::server
