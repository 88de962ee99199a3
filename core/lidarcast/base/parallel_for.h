// Splits [0, n) into contiguous blocks and runs them on the calling thread and helper threads.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

namespace lidarcast::internal {

inline int ResolveThreads(int threads) {
  if (threads > 0) return threads;
  return std::max(1u, std::thread::hardware_concurrency());
}

// Helper threads running ParallelFor blocks now, in the whole process.
inline std::atomic<int>& ParallelForHelpers() {
  static std::atomic<int> helpers{0};
  return helpers;
}

// Whether ParallelFor on this thread runs every block itself, taking no helper (background
// work: see background_thread.h).
inline bool& ParallelForWithoutHelpers() {
  thread_local bool alone = false;
  return alone;
}

// Takes up to `wanted` helpers such that callers' helpers together stay below the core count:
// a ParallelFor inside another one's block (a batch's windows, each parallel inside) or beside
// it (two engine workers) gets the cores that are left, often none, and runs its blocks itself,
// instead of putting more threads on busy cores.
inline int ReserveParallelForHelpers(int wanted) {
  const int limit = ResolveThreads(0) - 1;
  std::atomic<int>& helpers = ParallelForHelpers();
  int now = helpers.load();
  while (true) {
    const int take = std::max(0, std::min(wanted, limit - now));
    if (take == 0) return 0;
    if (helpers.compare_exchange_weak(now, now + take)) return take;
  }
}

// body(begin, end, block) is called once per block. There are min(threads (0: all cores),
// n / min_block) blocks, whatever runs them, so per-block results (partial sums) do not depend
// on how busy the machine is; the calling thread and the helpers it could reserve take blocks
// in turn until none is left. An exception thrown by a block (on any thread) is rethrown here
// after every started block has ended, never std::terminate; blocks not yet started when one
// throws still run. A helper that cannot be started leaves its share to the others.
inline void ParallelFor(int64_t n, int threads, int64_t min_block,
                        const std::function<void(int64_t, int64_t, int)>& body) {
  const int64_t max_blocks = std::max<int64_t>(1, n / std::max<int64_t>(1, min_block));
  const int blocks = static_cast<int>(std::min<int64_t>(ResolveThreads(threads), max_blocks));
  if (blocks <= 1) {
    body(0, n, 0);
    return;
  }
  std::mutex error_mutex;
  std::exception_ptr error;
  const int64_t step = (n + blocks - 1) / blocks;
  std::atomic<int> next{0};
  const auto run_blocks = [&] {
    for (int b = next++; b < blocks; b = next++) {
      const int64_t begin = std::min<int64_t>(n, b * step);
      try {
        body(begin, std::min<int64_t>(n, begin + step), b);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
      }
    }
  };
  const int reserved = ParallelForWithoutHelpers() ? 0 : ReserveParallelForHelpers(blocks - 1);
  std::vector<std::thread> workers;
  try {
    workers.reserve(reserved);
    for (int t = 0; t < reserved; ++t) workers.emplace_back(run_blocks);
  } catch (const std::exception&) {  // no memory or no thread: the others take its blocks
  }
  run_blocks();
  for (std::thread& t : workers) t.join();
  ParallelForHelpers() -= reserved;
  if (error) std::rethrow_exception(error);
}

}  // namespace lidarcast::internal
