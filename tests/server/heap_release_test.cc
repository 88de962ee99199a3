// When the server gives a burst's free heap memory back: after the burst, or once a period.
#include "lidarcast/server/heap_release.h"

#include <gtest/gtest.h>

#include "manual_time.h"

namespace lidarcast::server {
namespace {

using std::chrono::milliseconds;

class HeapReleaseTest : public ::testing::Test {
 protected:
  HeapReleaseTest()
      : release_(
            HeapReleaseOptions{milliseconds(2000), milliseconds(30000), 64}, time_,
            [this] { return free_; }, [this] { ++released_; }) {}
  testing::ManualTime time_;
  size_t free_ = 100;
  int released_ = 0;
  HeapRelease release_;
};

TEST_F(HeapReleaseTest, ReleasesOnceABurstIsOverAndNotWhileItLasts) {
  for (int i = 0; i < 20; ++i) {  // a scan every 100 ms for 2 s
    release_.ScanAccepted();
    time_.Advance(milliseconds(100));
    EXPECT_FALSE(release_.Tick());
  }
  time_.Advance(milliseconds(1900));
  EXPECT_TRUE(release_.Tick());  // 2 s without a scan
  EXPECT_EQ(released_, 1);
  time_.Advance(milliseconds(5000));
  EXPECT_FALSE(release_.Tick());  // still quiet: nothing new to give back
  release_.ScanAccepted();
  time_.Advance(milliseconds(2000));
  EXPECT_TRUE(release_.Tick());  // the next burst
  EXPECT_EQ(released_, 2);
}

TEST_F(HeapReleaseTest, UnderSteadyLoadReleasesOnceAPeriod) {
  int ticks_released = 0;
  for (int i = 0; i < 600; ++i) {  // 60 s of a scan every 100 ms
    release_.ScanAccepted();
    time_.Advance(milliseconds(100));
    ticks_released += release_.Tick();
  }
  EXPECT_EQ(ticks_released, 2);
}

TEST_F(HeapReleaseTest, KeepsASmallFreeHeap) {
  free_ = 10;  // under min_free_bytes
  release_.ScanAccepted();
  time_.Advance(milliseconds(60000));
  EXPECT_FALSE(release_.Tick());
  free_ = 100;
  EXPECT_TRUE(release_.Tick());
  EXPECT_EQ(released_, 1);
}

}  // namespace
}  // namespace lidarcast::server
