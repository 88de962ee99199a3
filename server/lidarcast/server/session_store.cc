#include "lidarcast/server/session_store.h"

#include "absl/strings/str_cat.h"

namespace lidarcast::server {

SessionStore::SessionStore(int max_sessions, int shards, const TimeSource* time)
    : max_sessions_(max_sessions), time_(time), shards_(shards) {}

SessionStore::Shard& SessionStore::ShardOf(const std::string& sensor_id) const {
  return shards_[std::hash<std::string>()(sensor_id) % shards_.size()];
}

bool SessionStore::Reserve() {
  int n = size_.load();
  while (n < max_sessions_) {
    if (size_.compare_exchange_weak(n, n + 1)) return true;
  }
  return false;
}

absl::StatusOr<std::shared_ptr<SensorSession>> SessionStore::GetOrCreate(
    const std::string& sensor_id, const Factory& make) {
  Shard& shard = ShardOf(sensor_id);
  std::lock_guard<std::mutex> lock(shard.mutex);
  auto it = shard.sessions.find(sensor_id);
  if (it != shard.sessions.end()) return it->second;
  if (!Reserve()) {
    return absl::ResourceExhaustedError(
        absl::StrCat("the server holds its maximum of ", max_sessions_, " sensor sessions"));
  }
  auto session = make();
  shard.sessions.emplace(sensor_id, session);
  return session;
}

absl::Status SessionStore::Replace(const std::shared_ptr<SensorSession>& session) {
  Shard& shard = ShardOf(session->sensor_id());
  std::lock_guard<std::mutex> lock(shard.mutex);
  auto it = shard.sessions.find(session->sensor_id());
  if (it != shard.sessions.end()) {
    if (it->second->settings().owner != session->settings().owner) {
      return absl::PermissionDeniedError(
          absl::StrCat("the session of sensor '", session->sensor_id(),
                       "' belongs to another caller; it may not be taken over"));
    }
    it->second->Close();
    it->second = session;
    return absl::OkStatus();
  }
  if (!Reserve()) {
    return absl::ResourceExhaustedError(
        absl::StrCat("the server holds its maximum of ", max_sessions_, " sensor sessions"));
  }
  shard.sessions.emplace(session->sensor_id(), session);
  return absl::OkStatus();
}

std::shared_ptr<SensorSession> SessionStore::Find(const std::string& sensor_id) const {
  Shard& shard = ShardOf(sensor_id);
  std::lock_guard<std::mutex> lock(shard.mutex);
  auto it = shard.sessions.find(sensor_id);
  return it == shard.sessions.end() ? nullptr : it->second;
}

std::shared_ptr<SensorSession> SessionStore::Remove(const std::string& sensor_id,
                                                    const SensorSession* only) {
  Shard& shard = ShardOf(sensor_id);
  std::lock_guard<std::mutex> lock(shard.mutex);
  auto it = shard.sessions.find(sensor_id);
  if (it == shard.sessions.end() || (only != nullptr && it->second.get() != only)) return nullptr;
  auto session = it->second;
  shard.sessions.erase(it);
  --size_;
  session->Close();
  return session;
}

std::vector<std::string> SessionStore::ExpireIdle(Clock::duration idle) {
  const Clock::time_point cutoff = time_->Now() - idle;
  std::vector<std::string> expired;
  for (Shard& shard : shards_) {
    std::lock_guard<std::mutex> lock(shard.mutex);
    for (auto it = shard.sessions.begin(); it != shard.sessions.end();) {
      if (!it->second->settings().stream_owned && it->second->last_active() < cutoff) {
        it->second->Close();
        expired.push_back(it->first);
        it = shard.sessions.erase(it);
        --size_;
      } else {
        ++it;
      }
    }
  }
  return expired;
}

}  // namespace lidarcast::server
