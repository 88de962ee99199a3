// One simulated sensor of lidarcast-loadtest: sends its scans open-loop at the run's rate, on a
// stream (dropped and re-opened at random with --disconnect_every_s) or as unary calls, and
// records every answer in the run's tally.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "lidarcast/client/client.h"
#include "lidarcast/client/sensor_stream.h"
#include "lidarcast/client_tools/load_options.h"
#include "lidarcast/client_tools/load_tally.h"
#include "lidarcast/v1/lidarcast.pb.h"

namespace lidarcast::client {

// What every sensor's sender shares in one run of the load; it outlives the senders and the
// unary calls still in flight.
struct LoadRunContext {
  using Clock = std::chrono::steady_clock;
  const LoadOptions* options = nullptr;  // the sensor ids' prefix, disconnects, the droppers
  Client* client = nullptr;
  const v1::SessionOptions* session = nullptr;
  int sensors = 0;
  int replay = 0;  // scans a re-opened stream sends again (P - 1)
  int64_t capture_period_us = 0;
  bool unary = false;
  // Sending starts at `start`, is measured from `measure_from` and stops at `end`.
  Clock::time_point start, measure_from, end;
  std::chrono::microseconds period{0};  // between one sensor's scans
  LoadTally* tally = nullptr;
  std::atomic<int>* unary_in_flight = nullptr;
};

class SensorSender {
 public:
  using Clock = std::chrono::steady_clock;

  // Sensor `sensor` (id <prefix>-<sensor>) of `ctx.sensors`, replaying `scans`.
  SensorSender(const LoadRunContext& ctx, const std::vector<v1::Scan>& scans, int sensor);

  // Sends until the run's end, then closes the stream or the unary session.
  void Run();

 private:
  bool OpenStream();
  // Drops the stream on purpose; the answers still due on it count as abandoned.
  void Disconnect();
  Clock::time_point NextDisconnectAfter(Clock::time_point t);
  void PushOnStream(const v1::Scan& scan, Clock::time_point when);
  // The call's answer may come after this sender is gone: it holds only the run's context.
  void SendUnary(v1::Scan scan, Clock::time_point when);
  // Closes the stream (counting its reconnects) or the unary session.
  void Finish();

  const LoadRunContext& ctx_;
  const std::vector<v1::Scan>& scans_;
  const int s_;
  const std::string id_;
  const double disconnect_s_;
  std::mt19937_64 rng_;
  std::exponential_distribution<double> disconnect_gap_;
  std::vector<Clock::time_point> scheduled_ = std::vector<Clock::time_point>(1 << 16);
  // Answers of the current stream, and scans sent on it, for the abandoned count.
  std::shared_ptr<std::atomic<int64_t>> stream_answered_ =
      std::make_shared<std::atomic<int64_t>>(0);
  int64_t stream_sent_ = 0;
  std::unique_ptr<SensorStream> stream_;  // last: its reader uses the members above
};

}  // namespace lidarcast::client
