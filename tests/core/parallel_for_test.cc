#include "lidarcast/base/parallel_for.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>
#include <vector>

namespace lidarcast::internal {
namespace {

TEST(ParallelFor, RunsEveryIndexOnce) {
  std::vector<std::atomic<int>> seen(1001);
  ParallelFor(1001, 4, 10, [&](int64_t begin, int64_t end, int) {
    for (int64_t i = begin; i < end; ++i) ++seen[i];
  });
  for (const auto& s : seen) EXPECT_EQ(s.load(), 1);
}

// Before, a block that threw on a worker thread ended the process (std::terminate), and one that
// threw on the calling thread left the workers unjoined (std::terminate as well).
TEST(ParallelFor, AnExceptionInAnyBlockReachesTheCallerAfterAllBlocksEnded) {
  for (int thrower = 0; thrower < 4; ++thrower) {
    std::atomic<int> finished{0};
    EXPECT_THROW(ParallelFor(400, 4, 100,
                             [&](int64_t, int64_t, int block) {
                               if (block == thrower) throw std::bad_alloc();
                               ++finished;
                             }),
                 std::bad_alloc)
        << "block " << thrower;
    EXPECT_EQ(finished.load(), 3) << "block " << thrower;
  }
}

// Nested and side-by-side calls share the cores: helpers of all calls together stay below the
// core count, the blocks (and so any per-block result) stay the same, and every block runs once.
TEST(ParallelFor, NestedCallsKeepTheirBlocksAndShareTheCores) {
  const int cores = ResolveThreads(0);
  std::atomic<int> running{0};
  std::atomic<int> most{0};
  const auto enter = [&] {
    const int now = ++running;
    int seen = most.load();
    while (now > seen && !most.compare_exchange_weak(seen, now)) {
    }
  };
  std::mutex mutex;
  std::vector<std::pair<int64_t, int64_t>> alone;
  ParallelFor(1000, 5, 10, [&](int64_t begin, int64_t end, int) {
    std::lock_guard<std::mutex> lock(mutex);
    alone.emplace_back(begin, end);
  });
  std::sort(alone.begin(), alone.end());
  ASSERT_EQ(alone.size(), 5u);
  std::vector<std::vector<std::pair<int64_t, int64_t>>> nested(3 * cores);
  std::vector<std::atomic<int>> seen(1000 * nested.size());
  ParallelFor(static_cast<int64_t>(nested.size()), static_cast<int>(nested.size()), 1,
              [&](int64_t first, int64_t last, int) {
                for (int64_t outer = first; outer < last; ++outer) {
                  ParallelFor(1000, 5, 10, [&](int64_t begin, int64_t end, int) {
                    enter();
                    for (int64_t i = begin; i < end; ++i) ++seen[outer * 1000 + i];
                    std::this_thread::sleep_for(std::chrono::milliseconds(2));
                    {
                      std::lock_guard<std::mutex> lock(mutex);
                      nested[outer].emplace_back(begin, end);
                    }
                    --running;
                  });
                }
              });
  for (const auto& s : seen) ASSERT_EQ(s.load(), 1);
  for (auto& blocks : nested) {
    std::sort(blocks.begin(), blocks.end());
    EXPECT_EQ(blocks, alone);
  }
  EXPECT_LE(most.load(), cores);
  EXPECT_EQ(ParallelForHelpers().load(), 0);
}

}  // namespace
}  // namespace lidarcast::internal
