// Which scans a lossy link loses: a two-state (Gilbert) model, so that losses come in bursts.
#pragma once

#include <cstdint>
#include <random>

namespace lidarcast::client {

class ScanDropper {
 public:
  // `rate`: the long-run share of scans lost, in [0, 1); `mean_burst`: scans lost in a row on
  // average (at least 1).
  ScanDropper(double rate, double mean_burst, uint64_t seed);

  // Whether the next scan is lost.
  bool Drop();

 private:
  double enter_;  // P(lose the next scan | the last one arrived)
  double stay_;   // P(lose the next scan | the last one was lost)
  bool dropping_ = false;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
};

}  // namespace lidarcast::client
