// When the server gives back to the system the memory that a burst of windows left free in the
// heap. Between releases the heap keeps it for the next windows (allocator_tuning.h: faulting
// it in afresh is what made concurrent windows slow), so a release comes once a burst is over
// (no scan accepted for quiet_for since the scans that followed the last release), or at most
// once a period under steady load, and only where more than min_free_bytes lie free.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>

#include "lidarcast/server/clock.h"

namespace lidarcast::server {

struct HeapReleaseOptions {
  std::chrono::milliseconds quiet_for{2000};
  std::chrono::milliseconds period{30000};
  size_t min_free_bytes = size_t{64} << 20;
};

class HeapRelease {
 public:
  // free_bytes and release: the heap's (FreeHeapBytes and ReleaseFreeHeapMemory by default).
  explicit HeapRelease(HeapReleaseOptions options, const TimeSource& time = SteadyTime(),
                       std::function<size_t()> free_bytes = nullptr,
                       std::function<void()> release = nullptr);

  void ScanAccepted();  // from any thread

  // From the one thread that calls it (the housekeeping thread, at normal priority): releases
  // where it is time; whether it did.
  bool Tick();

 private:
  const HeapReleaseOptions options_;
  const TimeSource& time_;
  const std::function<size_t()> free_bytes_;
  const std::function<void()> release_;
  std::atomic<int64_t> last_accepted_ns_{0};  // since the clock's epoch; 0: none yet
  int64_t last_release_ns_ = 0;               // Tick's alone
};

}  // namespace lidarcast::server
