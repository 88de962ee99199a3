// All sensor sessions, sharded by sensor id so that many sensors can look theirs up at once.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/server/sensor_session.h"

namespace lidarcast::server {

class SessionStore {
 public:
  explicit SessionStore(int max_sessions, int shards = 16, const TimeSource* time = &SteadyTime());

  using Factory = std::function<std::shared_ptr<SensorSession>()>;
  // The sensor's session, created with `make` when there is none (RESOURCE_EXHAUSTED at the cap).
  absl::StatusOr<std::shared_ptr<SensorSession>> GetOrCreate(const std::string& sensor_id,
                                                             const Factory& make);
  // Installs a new session for the sensor, closing the one it replaces (a reconnecting stream
  // takes its sensor over). RESOURCE_EXHAUSTED when the sensor is new and the store is full,
  // PERMISSION_DENIED when the sensor's session belongs to another owner.
  absl::Status Replace(const std::shared_ptr<SensorSession>& session);
  std::shared_ptr<SensorSession> Find(const std::string& sensor_id) const;
  // Removes and closes the sensor's session; with `only`, only if it is still that session.
  std::shared_ptr<SensorSession> Remove(const std::string& sensor_id,
                                        const SensorSession* only = nullptr);
  // Removes and closes PredictNext sessions idle for longer than `idle`; returns their sensor ids.
  std::vector<std::string> ExpireIdle(Clock::duration idle);
  int size() const { return size_.load(); }

 private:
  struct Shard {
    mutable std::mutex mutex;
    std::unordered_map<std::string, std::shared_ptr<SensorSession>> sessions;
  };
  Shard& ShardOf(const std::string& sensor_id) const;
  bool Reserve();

  const int max_sessions_;
  const TimeSource* const time_;
  mutable std::vector<Shard> shards_;
  std::atomic<int> size_{0};
};

}  // namespace lidarcast::server
