#include "lidarcast/server/log_rate_limiter.h"

#include <gtest/gtest.h>

#include <thread>

namespace lidarcast::server {
namespace {

TEST(LogRateLimiter, LetsABurstThroughThenCountsWhatItHoldsBack) {
  LogRateLimiter limiter(/*per_second=*/20, /*burst=*/3);
  int64_t suppressed = -1;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(limiter.Allow(&suppressed));
    EXPECT_EQ(suppressed, 0);
  }
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(limiter.Allow(&suppressed));
  std::this_thread::sleep_for(std::chrono::milliseconds(120));  // refills about 2 lines
  ASSERT_TRUE(limiter.Allow(&suppressed));
  EXPECT_EQ(suppressed, 5);
  ASSERT_TRUE(limiter.Allow(&suppressed));
  EXPECT_EQ(suppressed, 0);
}

}  // namespace
}  // namespace lidarcast::server
