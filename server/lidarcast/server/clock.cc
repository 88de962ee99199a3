#include "lidarcast/server/clock.h"

namespace lidarcast::server {
namespace {

class SteadyTimeSource final : public TimeSource {
 public:
  Clock::time_point Now() const override { return Clock::now(); }
};

}  // namespace

const TimeSource& SteadyTime() {
  static const SteadyTimeSource* const time = new SteadyTimeSource();
  return *time;
}

}  // namespace lidarcast::server
