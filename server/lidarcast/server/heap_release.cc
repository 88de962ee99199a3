#include "lidarcast/server/heap_release.h"

#include <utility>

#include "lidarcast/base/allocator_tuning.h"

namespace lidarcast::server {
namespace {

int64_t Nanoseconds(Clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}

}  // namespace

HeapRelease::HeapRelease(HeapReleaseOptions options, const TimeSource& time,
                         std::function<size_t()> free_bytes, std::function<void()> release)
    : options_(options),
      time_(time),
      free_bytes_(free_bytes ? std::move(free_bytes) : std::function<size_t()>(FreeHeapBytes)),
      release_(release ? std::move(release) : std::function<void()>(ReleaseFreeHeapMemory)),
      last_release_ns_(Nanoseconds(time.Now())) {}

void HeapRelease::ScanAccepted() {
  last_accepted_ns_.store(Nanoseconds(time_.Now()), std::memory_order_relaxed);
}

bool HeapRelease::Tick() {
  const int64_t now = Nanoseconds(time_.Now());
  const int64_t accepted = last_accepted_ns_.load(std::memory_order_relaxed);
  const auto ns = [](std::chrono::milliseconds d) {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(d).count();
  };
  const bool burst_over = accepted > last_release_ns_ && now - accepted >= ns(options_.quiet_for);
  const bool due = now - last_release_ns_ >= ns(options_.period);
  if (!burst_over && !due) return false;
  if (free_bytes_() < options_.min_free_bytes) return false;
  release_();
  last_release_ns_ = now;
  return true;
}

}  // namespace lidarcast::server
