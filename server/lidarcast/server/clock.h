// The server's time: a steady clock, read through a TimeSource that the batcher and the session
// store take, so that their tests advance time instead of sleeping.
#pragma once

#include <chrono>

namespace lidarcast::server {

using Clock = std::chrono::steady_clock;

class TimeSource {
 public:
  virtual ~TimeSource() = default;
  virtual Clock::time_point Now() const = 0;
};

// Clock::now(); lives as long as the process.
const TimeSource& SteadyTime();

}  // namespace lidarcast::server
