// A TimeSource that moves only when a test says so.
#pragma once

#include <atomic>

#include "lidarcast/server/clock.h"

namespace lidarcast::testing {

class ManualTime final : public server::TimeSource {
 public:
  server::Clock::time_point Now() const override {
    return server::Clock::time_point(server::Clock::duration(now_.load()));
  }
  void Advance(server::Clock::duration by) { now_ += by.count(); }

 private:
  std::atomic<server::Clock::rep> now_{server::Clock::now().time_since_epoch().count()};
};

}  // namespace lidarcast::testing
