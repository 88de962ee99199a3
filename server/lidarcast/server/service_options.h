// The server's settings: its limits, sessions, batching, memory, models and authorisation (the
// flags of lidarcast-server).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "lidarcast/server/batcher.h"
#include "lidarcast/server/caller_identity.h"
#include "lidarcast/server/heap_release.h"
#include "lidarcast/server/model_versions.h"
#include "lidarcast/server/sensor_mismatch.h"

namespace lidarcast::server {

struct ServiceOptions {
  std::string model_path;
  std::string precision = "fp32";  // as the engine was loaded
  size_t max_points_per_scan = 500000;
  int max_sessions = 1024;
  // Sessions keep their sensor's odometry (sensor_session.h): windows without the client's poses
  // are placed by it instead of registering each window's scans again.
  bool session_odometry = true;
  int session_idle_timeout_s = 300;  // PredictNext sessions
  // A stream scan whose window has not reached an engine within this time is answered with
  // DEADLINE_EXCEEDED (0: only the stream's own deadline).
  int stream_scan_timeout_ms = 1000;
  // Unanswered scans a stream may have before the server stops reading from it.
  int max_unanswered_per_stream = 4;
  // Bytes of answers one stream may have waiting to be written before the server stops reading
  // from it (one answer always may), and all streams together before new scans are answered with
  // RESOURCE_EXHAUSTED instead of being computed.
  int64_t max_unwritten_bytes_per_stream = int64_t{32} << 20;
  int64_t max_unwritten_bytes = int64_t{256} << 20;
  // A stream whose answer has waited this long to be written (the client reads nothing) is
  // cancelled with RESOURCE_EXHAUSTED (0: never).
  int write_stall_timeout_ms = 10000;
  // How often the housekeeping thread expires idle sessions and cancels stalled streams.
  int housekeeping_period_ms = 250;
  // Windows one sensor session may have queued or computing (RESOURCE_EXHAUSTED beyond).
  int max_queued_per_sensor = 4;
  // A scan's sequence number may jump at most this far past the session's last one.
  uint64_t max_sequence_jump = 1000000;
  // How far (a fraction of the period) a step between scans may be off a whole number of periods
  // before it counts as a gap.
  double gap_tolerance = 0.2;
  // Session open and end log lines per second at most (bursts of 5 s worth).
  double session_log_per_s = 20;
  // Bearer tokens (--auth_tokens); empty: callers are told apart by their mTLS identity only.
  TokenTable auth_tokens;
  BatcherOptions batcher;
  // When the memory a burst of windows left free goes back to the system (heap_release.h).
  HeapReleaseOptions heap_release;
  // Scans unlike their model's sensor: flagged, refused or not checked (sensor_mismatch.h).
  SensorMismatchOptions sensor_mismatch;
  // Run the network once per batch size up to max_batch_size before serving: oneDNN builds its
  // kernels per shape, and the first call of each size is several times slower.
  bool warm_up = true;
  // Bytes of freed CPU tensor blocks the caching allocator may keep for reuse (0: no bound). The
  // warm-up's blocks of every batch size are released after it either way.
  size_t cpu_cache_bytes = size_t{1} << 30;
  // A model repository (--model_repository; empty: the one model_path, for the server's life).
  RepositoryOptions repository;
  int repository_poll_s = 0;  // how often the repository is scanned for changes (0: on SIGHUP)
};

}  // namespace lidarcast::server
