// Splits [0, n) into contiguous blocks run on up to `threads` std::threads (0: all cores).
#pragma once

#include <algorithm>
#include <cstdint>
#include <functional>
#include <thread>
#include <vector>

namespace lidarcast::internal {

inline int ResolveThreads(int threads) {
  if (threads > 0) return threads;
  return std::max(1u, std::thread::hardware_concurrency());
}

// body(begin, end, block) is called once per block.
inline void ParallelFor(int64_t n, int threads, int64_t min_block,
                        const std::function<void(int64_t, int64_t, int)>& body) {
  const int64_t max_blocks = std::max<int64_t>(1, n / std::max<int64_t>(1, min_block));
  const int blocks = static_cast<int>(std::min<int64_t>(ResolveThreads(threads), max_blocks));
  if (blocks <= 1) {
    body(0, n, 0);
    return;
  }
  std::vector<std::thread> workers;
  workers.reserve(blocks - 1);
  const int64_t step = (n + blocks - 1) / blocks;
  for (int b = 1; b < blocks; ++b) {
    const int64_t begin = std::min<int64_t>(n, b * step);
    const int64_t end = std::min<int64_t>(n, begin + step);
    workers.emplace_back(body, begin, end, b);
  }
  body(0, std::min<int64_t>(n, step), 0);
  for (std::thread& t : workers) t.join();
}

}  // namespace lidarcast::internal
