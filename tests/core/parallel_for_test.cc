#include "lidarcast/base/parallel_for.h"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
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

}  // namespace
}  // namespace lidarcast::internal
