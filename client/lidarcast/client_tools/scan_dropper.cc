#include "lidarcast/client_tools/scan_dropper.h"

#include <algorithm>

namespace lidarcast::client {

// In the stationary state the lost share is enter / (enter + 1 - stay), with 1 - stay = 1/burst.
ScanDropper::ScanDropper(double rate, double mean_burst, uint64_t seed)
    : enter_(rate <= 0 ? 0.0 : std::min(1.0, rate / ((1.0 - rate) * mean_burst))),
      stay_(rate <= 0 ? 0.0 : 1.0 - 1.0 / mean_burst),
      rng_(seed) {}

bool ScanDropper::Drop() {
  dropping_ = uniform_(rng_) < (dropping_ ? stay_ : enter_);
  return dropping_;
}

}  // namespace lidarcast::client
