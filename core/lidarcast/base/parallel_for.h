// Splits [0, n) into contiguous blocks run on up to `threads` std::threads (0: all cores).
#pragma once

#include <algorithm>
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

// body(begin, end, block) is called once per block. An exception thrown by a block (on any
// thread) is rethrown here after every block has ended, never std::terminate; a thread that cannot
// be started leaves its blocks to the calling thread.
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
  const auto guarded = [&](int64_t begin, int64_t end, int block) {
    try {
      body(begin, end, block);
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
    }
  };
  const int64_t step = (n + blocks - 1) / blocks;
  const auto block_range = [&](int b) {
    const int64_t begin = std::min<int64_t>(n, b * step);
    return std::pair<int64_t, int64_t>(begin, std::min<int64_t>(n, begin + step));
  };
  std::vector<std::thread> workers;
  int started = 1;
  try {
    workers.reserve(blocks - 1);
    for (; started < blocks; ++started) {
      const auto [begin, end] = block_range(started);
      workers.emplace_back(guarded, begin, end, started);
    }
  } catch (const std::exception&) {  // no memory or no thread: the rest runs here
  }
  guarded(0, block_range(0).second, 0);
  for (int b = started; b < blocks; ++b) guarded(block_range(b).first, block_range(b).second, b);
  for (std::thread& t : workers) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace lidarcast::internal
