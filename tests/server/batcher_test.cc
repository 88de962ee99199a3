#include "lidarcast/server/batcher.h"

#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <future>
#include <mutex>
#include <thread>

#include "lidarcast/predict/engine_predictor.h"
#include "manual_time.h"
#include "test_server.h"

namespace lidarcast::server {
namespace {

// A predictor that counts calls and, while held, keeps each call waiting until released: a test
// knows what is computing and what is queued without sleeping.
class GatedIdentity : public Predictor {
 public:
  std::string name() const override { return "identity"; }
  absl::StatusOr<PredictorOutput> Predict(const PredictorInput& in) const override {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      ++started_;
      changed_.notify_all();
      changed_.wait(lock, [this] { return !held_; });
    }
    ++calls;
    PredictorOutput o;
    o.ranges.push_back(in.past_ranges.back());
    o.mask_prob.emplace_back(in.past_ranges.back().size(), 1.0f);
    return o;
  }
  void Hold() {
    std::lock_guard<std::mutex> lock(mutex_);
    held_ = true;
  }
  void Release() {
    std::lock_guard<std::mutex> lock(mutex_);
    held_ = false;
    changed_.notify_all();
  }
  // Returns once `n` calls have begun.
  void WaitStarted(int n) const {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return started_ >= n; });
  }
  mutable std::atomic<int> calls{0};

 private:
  mutable std::mutex mutex_;
  mutable std::condition_variable changed_;
  mutable int started_ = 0;
  bool held_ = false;
};

struct Fixture {
  explicit Fixture(BatcherOptions options) {
    options.time = &time;
    engine = testing::SmallTestEngine();
    tcnet = std::make_unique<EnginePredictor>(engine.get());
    slow = std::make_unique<GatedIdentity>();
    identity = slow.get();
    batcher = std::make_unique<Batcher>(options, nullptr);
    EXPECT_TRUE(batcher
                    ->AddQueue("tcnet", NetworkBatches(tcnet.get()),
                               {options.max_batch_size, options.max_queue_delay_us})
                    .ok());
    EXPECT_TRUE(batcher->AddQueue("identity", OneWindowAtATime(slow.get()), {}).ok());
    EXPECT_EQ(batcher->AddQueue("identity", OneWindowAtATime(slow.get()), {}).code(),
              absl::StatusCode::kAlreadyExists);
  }
  std::shared_ptr<WorkItem> Item(const std::string& predictor,
                                 std::promise<absl::StatusOr<WorkResult>>* result,
                                 Clock::time_point deadline = Clock::time_point::max()) {
    auto item = std::make_shared<WorkItem>();
    item->predictor = predictor;
    const NetworkConfig& c = engine->metadata().network;
    item->input.past_ranges.assign(c.past_frames, std::vector<float>(c.height * c.width, 10.0f));
    item->submitted = time.Now();
    item->deadline = deadline;
    item->done = [result](absl::StatusOr<WorkResult> r) { result->set_value(std::move(r)); };
    return item;
  }
  std::unique_ptr<Engine> engine;
  std::unique_ptr<EnginePredictor> tcnet;
  testing::ManualTime time;
  std::unique_ptr<GatedIdentity> slow;
  GatedIdentity* identity = nullptr;
  std::unique_ptr<Batcher> batcher;
};

TEST(Batcher, EachQueueBatchesWithItsOwnFunctionAndSizes) {
  Batcher batcher(BatcherOptions{}, nullptr);
  std::mutex mutex;
  std::vector<std::pair<std::string, size_t>> calls;  // queue, batch size
  const auto recording = [&](const std::string& name) {
    return [&, name](const std::vector<const PredictorInput*>& inputs)
               -> absl::StatusOr<std::vector<PredictorOutput>> {
      std::lock_guard<std::mutex> lock(mutex);
      calls.emplace_back(name, inputs.size());
      return std::vector<PredictorOutput>(inputs.size());
    };
  };
  ASSERT_TRUE(batcher.AddQueue("pairs", recording("pairs"), {2, 300000}).ok());
  ASSERT_TRUE(batcher.AddQueue("singles", recording("singles"), {}).ok());
  EXPECT_TRUE(batcher.Serves("pairs"));
  EXPECT_FALSE(batcher.Serves("tcnet"));
  std::vector<std::promise<absl::StatusOr<WorkResult>>> results(4);
  for (int i = 0; i < 4; ++i) {
    auto item = std::make_shared<WorkItem>();
    item->predictor = i % 2 == 0 ? "pairs" : "singles";
    item->sensor_id = "s-" + std::to_string(i);
    item->submitted = Clock::now();
    item->done = [&results, i](absl::StatusOr<WorkResult> r) {
      results[i].set_value(std::move(r));
    };
    ASSERT_TRUE(batcher.Submit(item).ok());
  }
  for (auto& r : results) ASSERT_TRUE(r.get_future().get().ok());
  std::vector<std::pair<std::string, size_t>> pairs, singles;
  for (const auto& c : calls) (c.first == "pairs" ? pairs : singles).push_back(c);
  ASSERT_EQ(pairs.size(), 1u);  // both "pairs" windows in one batch of two
  EXPECT_EQ(pairs[0].second, 2u);
  ASSERT_EQ(singles.size(), 2u);
  EXPECT_EQ(singles[0].second, 1u);
  auto unknown = std::make_shared<WorkItem>();
  unknown->predictor = "nope";
  EXPECT_EQ(batcher.Submit(unknown).code(), absl::StatusCode::kInvalidArgument);
}

TEST(Batcher, NetworkWindowsSubmittedTogetherRunAsOneBatch) {
  BatcherOptions o;
  o.max_batch_size = 4;
  o.max_queue_delay_us = 200000;
  Fixture f(o);
  std::vector<std::promise<absl::StatusOr<WorkResult>>> results(4);
  for (auto& r : results) ASSERT_TRUE(f.batcher->Submit(f.Item("tcnet", &r)).ok());
  for (auto& r : results) {
    absl::StatusOr<WorkResult> w = r.get_future().get();
    ASSERT_TRUE(w.ok()) << w.status();
    EXPECT_EQ(w->batch_size, 4);
    EXPECT_EQ(static_cast<int>(w->output.ranges.size()), f.engine->future_frames());
  }
}

TEST(Batcher, ALoneWindowRunsAfterTheQueueDelay) {
  BatcherOptions o;
  o.max_batch_size = 8;
  o.max_queue_delay_us = 1000;
  Fixture f(o);
  std::promise<absl::StatusOr<WorkResult>> r;
  ASSERT_TRUE(f.batcher->Submit(f.Item("tcnet", &r)).ok());
  f.time.Advance(std::chrono::microseconds(1000));  // the queue delay passes with nothing more
  absl::StatusOr<WorkResult> w = r.get_future().get();
  ASSERT_TRUE(w.ok());
  EXPECT_EQ(w->batch_size, 1);
}

TEST(Batcher, AFullQueueRefusesAtOnce) {
  BatcherOptions o;
  o.max_queue_size = 2;
  Fixture f(o);
  f.identity->Hold();
  std::vector<std::promise<absl::StatusOr<WorkResult>>> results(4);
  ASSERT_TRUE(f.batcher->Submit(f.Item("identity", &results[0])).ok());
  f.identity->WaitStarted(1);  // computing, no longer queued
  EXPECT_TRUE(f.batcher->Submit(f.Item("identity", &results[1])).ok());
  EXPECT_TRUE(f.batcher->Submit(f.Item("identity", &results[2])).ok());
  EXPECT_EQ(f.batcher->Submit(f.Item("identity", &results[3])).code(),
            absl::StatusCode::kResourceExhausted);
  f.identity->Release();
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(results[i].get_future().get().ok());
}

TEST(Batcher, ExpiredWorkIsAnsweredWithoutComputing) {
  Fixture f(BatcherOptions{});
  f.identity->Hold();
  std::promise<absl::StatusOr<WorkResult>> first, late;
  ASSERT_TRUE(f.batcher->Submit(f.Item("identity", &first)).ok());
  f.identity->WaitStarted(1);
  ASSERT_TRUE(
      f.batcher->Submit(f.Item("identity", &late, f.time.Now() + std::chrono::milliseconds(10)))
          .ok());
  f.time.Advance(std::chrono::milliseconds(11));  // the late window's deadline passes in the queue
  f.identity->Release();
  EXPECT_TRUE(first.get_future().get().ok());
  EXPECT_EQ(late.get_future().get().status().code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_EQ(f.identity->calls.load(), 1);
}

TEST(Batcher, WithdrawnWorkIsNeverAnswered) {
  Fixture f(BatcherOptions{});
  f.identity->Hold();
  std::promise<absl::StatusOr<WorkResult>> first, second;
  ASSERT_TRUE(f.batcher->Submit(f.Item("identity", &first)).ok());
  f.identity->WaitStarted(1);  // the worker has the first
  auto item = f.Item("identity", &second);
  ASSERT_TRUE(f.batcher->Submit(item).ok());
  EXPECT_TRUE(f.batcher->Withdraw(item));
  EXPECT_FALSE(f.batcher->Withdraw(item));
  f.identity->Release();
  EXPECT_TRUE(first.get_future().get().ok());
  f.batcher->Stop();
  EXPECT_EQ(f.identity->calls.load(), 1);
}

// A model version's queue goes only once nothing of it is queued or computing.
TEST(Batcher, AQueueIsRemovedOnlyWhenNothingOfItIsQueuedOrComputing) {
  Fixture f(BatcherOptions{});
  f.identity->Hold();
  std::promise<absl::StatusOr<WorkResult>> first, second;
  ASSERT_TRUE(f.batcher->Submit(f.Item("identity", &first)).ok());
  f.identity->WaitStarted(1);  // computing
  EXPECT_EQ(f.batcher->RemoveQueue("identity").code(), absl::StatusCode::kFailedPrecondition);
  ASSERT_TRUE(f.batcher->Submit(f.Item("identity", &second)).ok());
  EXPECT_EQ(f.batcher->RemoveQueue("identity").code(), absl::StatusCode::kFailedPrecondition);
  f.identity->Release();
  EXPECT_TRUE(first.get_future().get().ok());
  EXPECT_TRUE(second.get_future().get().ok());
  // The worker lets go of the queue just after the answer: retried as housekeeping would.
  absl::Status removed;
  for (int i = 0; i < 200; ++i) {
    removed = f.batcher->RemoveQueue("identity");
    if (removed.ok()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_TRUE(removed.ok()) << removed;
  EXPECT_FALSE(f.batcher->Serves("identity"));
  EXPECT_EQ(f.batcher->RemoveQueue("identity").code(), absl::StatusCode::kNotFound);
  std::promise<absl::StatusOr<WorkResult>> after;
  EXPECT_EQ(f.batcher->Submit(f.Item("identity", &after)).code(),
            absl::StatusCode::kInvalidArgument);
  // The other queue serves on.
  std::promise<absl::StatusOr<WorkResult>> network;
  ASSERT_TRUE(f.batcher->Submit(f.Item("tcnet", &network)).ok());
  EXPECT_TRUE(network.get_future().get().ok());
}

TEST(Batcher, StopFinishesQueuedWorkThenRefuses) {
  Fixture f(BatcherOptions{});
  f.identity->Hold();
  std::vector<std::promise<absl::StatusOr<WorkResult>>> results(3);
  for (auto& r : results) ASSERT_TRUE(f.batcher->Submit(f.Item("identity", &r)).ok());
  f.identity->WaitStarted(1);  // one computing, two queued
  f.identity->Release();
  f.batcher->Stop();
  for (auto& r : results) EXPECT_TRUE(r.get_future().get().ok());
  std::promise<absl::StatusOr<WorkResult>> after;
  EXPECT_EQ(f.batcher->Submit(f.Item("identity", &after)).code(), absl::StatusCode::kUnavailable);
}

}  // namespace
TEST(Batcher, OneBadWindowFailsOnlyItselfNotItsBatch) {
  BatcherOptions o;
  o.max_batch_size = 3;
  o.max_queue_delay_us = 200000;
  Fixture f(o);
  std::vector<std::promise<absl::StatusOr<WorkResult>>> results(3);
  for (int i = 0; i < 3; ++i) {
    auto item = f.Item("tcnet", &results[i]);
    if (i == 1) item->input.past_ranges.back().resize(7);  // the network refuses this window
    ASSERT_TRUE(f.batcher->Submit(item).ok());
  }
  EXPECT_TRUE(results[0].get_future().get().ok());
  EXPECT_FALSE(results[1].get_future().get().ok());
  EXPECT_TRUE(results[2].get_future().get().ok());
}

TEST(Batcher, AThrowingAnswerBecomesAnErrorAndTheWorkerGoesOn) {
  Fixture f(BatcherOptions{});
  std::promise<absl::StatusOr<WorkResult>> second;
  std::atomic<int> calls{0};
  std::promise<absl::Status> first;
  auto item = f.Item("identity", &second);
  item->done = [&](absl::StatusOr<WorkResult> r) {
    if (++calls == 1 && r.ok()) throw std::bad_alloc();
    first.set_value(r.status());
  };
  ASSERT_TRUE(f.batcher->Submit(item).ok());
  EXPECT_EQ(first.get_future().get().code(), absl::StatusCode::kInternal);
  ASSERT_TRUE(f.batcher->Submit(f.Item("identity", &second)).ok());
  EXPECT_TRUE(second.get_future().get().ok());
}

TEST(Batcher, ServesSensorsRoundRobinSoAFloodDelaysOthersByOneWindow) {
  Fixture f(BatcherOptions{});
  f.identity->Hold();
  std::mutex order_mutex;
  std::vector<std::string> order;
  std::vector<std::promise<absl::StatusOr<WorkResult>>> results(7);
  auto submit = [&](int i, const std::string& sensor) {
    auto item = f.Item("identity", &results[i]);
    item->sensor_id = sensor;
    item->done = [&, i, sensor](absl::StatusOr<WorkResult> r) {
      {
        std::lock_guard<std::mutex> lock(order_mutex);
        order.push_back(sensor);
      }
      results[i].set_value(std::move(r));
    };
    ASSERT_TRUE(f.batcher->Submit(item).ok());
  };
  submit(0, "greedy");
  f.identity->WaitStarted(1);
  for (int i = 1; i < 6; ++i) submit(i, "greedy");
  submit(6, "calm");  // queued behind five of the greedy sensor's windows
  f.identity->Release();
  for (auto& r : results) ASSERT_TRUE(r.get_future().get().ok());
  // The worker had taken the first greedy window already; the calm sensor's comes next (FIFO
  // would have served it last).
  const int calm = static_cast<int>(std::find(order.begin(), order.end(), "calm") - order.begin());
  EXPECT_EQ(calm, 1) << "served " << calm + 1 << "th";
}

}  // namespace lidarcast::server
