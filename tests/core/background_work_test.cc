// The process-wide settings of a serving process: its allocator and its background threads.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include "lidarcast/base/allocator_tuning.h"
#include "lidarcast/base/background_thread.h"
#include "lidarcast/base/parallel_for.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace lidarcast {
namespace {

int ThreadNice() {
  errno = 0;
  return getpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)));
}

#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
TEST(AllocatorTuning, AWindowSizedBufferComesFromTheHeapNotItsOwnMapping) {
  TuneAllocatorForWindows();
  const size_t mapped_before = mallinfo2().hblks;
  // 8 MB: a few of a 64 x 2048 window's images; glibc maps anything above 128 KB by default.
  auto buffer = std::make_unique<std::vector<float>>(2 << 20, 1.0f);
  EXPECT_EQ(mallinfo2().hblks, mapped_before);
  EXPECT_FLOAT_EQ((*buffer)[12345], 1.0f);
}

double ResidentMb() {
  long pages = 0, resident = 0;
  FILE* f = std::fopen("/proc/self/statm", "r");
  if (f == nullptr) return -1;
  const int read = std::fscanf(f, "%ld %ld", &pages, &resident);
  std::fclose(f);
  return read == 2 ? static_cast<double>(resident) * sysconf(_SC_PAGESIZE) / (1 << 20) : -1;
}

TEST(AllocatorTuning, FreedWindowsStayResidentUntilTheHeapReleasesThem) {
  TuneAllocatorForWindows();
  // 96 MB of 2 MB buffers, then a small block above them that keeps the heap's top in use.
  std::vector<std::unique_ptr<std::vector<float>>> windows;
  for (int i = 0; i < 48; ++i)
    windows.push_back(std::make_unique<std::vector<float>>(512 << 10, 1.0f));
  auto above = std::make_unique<std::vector<float>>(1024, 2.0f);
  windows.clear();
  EXPECT_GE(FreeHeapBytes(), size_t{96} << 20);
  const double before = ResidentMb();
  ReleaseFreeHeapMemory();
  const double after = ResidentMb();
  EXPECT_GT(before - after, 80.0) << before << " MB -> " << after << " MB";
  EXPECT_FLOAT_EQ((*above)[1], 2.0f);
}
#endif

TEST(BackgroundThread, RunsAtTheLowestPriorityAndParallelForTakesNoHelper) {
  const int nice_before = ThreadNice();
  std::set<std::thread::id> ran_on;
  int nice_in_background = 0;
  bool lowered = false;
  std::thread background([&] {
    lowered = RunThisThreadInTheBackground();
    nice_in_background = ThreadNice();
    std::mutex mutex;
    internal::ParallelFor(64, 4, 1, [&](int64_t, int64_t, int) {
      std::lock_guard<std::mutex> lock(mutex);
      ran_on.insert(std::this_thread::get_id());
    });
    ran_on.insert(std::this_thread::get_id());
  });
  background.join();
  EXPECT_EQ(ran_on.size(), 1u);  // every block on the background thread itself
  if (lowered) {
    EXPECT_EQ(nice_in_background, 19);
  }
  EXPECT_EQ(ThreadNice(), nice_before);  // the rest of the process keeps its priority
  // Elsewhere ParallelFor still takes helpers where the machine has cores for them.
  std::set<std::thread::id> here;
  std::mutex mutex;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  internal::ParallelFor(64, 4, 1, [&](int64_t, int64_t, int) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      here.insert(std::this_thread::get_id());
    }
    // Waits for a second thread to take a block, however slowly a busy machine starts it.
    while (std::chrono::steady_clock::now() < give_up) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (here.size() > 1) break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  if (internal::ResolveThreads(0) > 1) {
    EXPECT_GT(here.size(), 1u);
  }
}

}  // namespace
}  // namespace lidarcast
