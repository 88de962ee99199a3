// One sensor's recent past: a ring buffer of its last P range images, stored as uint16 codes of
// the wire format (2 bytes a pixel: 1.3 MB at 64 x 2048 x 5), and the options it is served with.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "lidarcast/kitti_io.h"
#include "lidarcast/predictor.h"

namespace lidarcast::server {

using Clock = std::chrono::steady_clock;

struct SessionSettings {
  std::string predictor = "tcnet";
  int prediction_encoding = 1;  // lidarcast.v1.PredictionEncoding
  bool latest_wins = false;
  bool stream_owned = false;  // a stream's session lives as long as the stream, never idles out
  // Who opened the session: the caller's authenticated identity ("" when auth is off). Only the
  // same identity may feed, take over or close it.
  std::string owner;
  // A scan's sequence number may be at most this far above the last accepted one.
  uint64_t max_sequence_jump = 1000000;
};

class SensorSession {
 public:
  SensorSession(std::string sensor_id, int past_frames, int pixels, SessionSettings settings);

  const std::string& sensor_id() const { return sensor_id_; }
  const SessionSettings& settings() const { return settings_; }

  // Appends a scan's ranges (-1 invalid) if its sequence number is above the last accepted one;
  // otherwise the session is left unchanged and the status says why. Returns the scans still
  // needed before a window is complete; at 0, *window receives the last P images, oldest first,
  // and their poses when every one of them had a pose (in one step, so that concurrent callers
  // each get the window of their own scan).
  absl::StatusOr<int> Accept(uint64_t sequence, const std::vector<float>& ranges,
                             const std::optional<Pose>& pose, PredictorInput* window);

  // Takes back the scan of `sequence` when it is still the last one accepted (its window was
  // refused by a full queue or missed its deadline before it was computed), so that the client's
  // retry of the same scan is accepted. False when a newer scan came since or it was not accepted.
  bool Revert(uint64_t sequence);

  // Windows of this sensor queued or computing: a reservation per window, refused at `max`, so
  // that one sensor cannot fill the shared queue.
  bool TryReserveWindow(int max);
  void ReleaseWindow() { queued_windows_.fetch_sub(1); }
  int queued_windows() const { return queued_windows_.load(); }

  uint64_t scans_accepted() const;
  Clock::time_point last_active() const;
  // A closed session accepts nothing more (its sensor was closed, expired or taken over).
  void Close();
  bool closed() const;

 private:
  PredictorInput WindowLocked() const;

  const std::string sensor_id_;
  const int past_frames_;
  const int pixels_;
  const SessionSettings settings_;
  std::atomic<int> queued_windows_{0};
  mutable std::mutex mutex_;
  std::vector<std::vector<uint16_t>> ring_;  // past_frames_ slots
  std::vector<std::optional<Pose>> poses_;
  // What the last Accept overwrote, for Revert.
  std::vector<uint16_t> overwritten_ranges_;
  std::optional<Pose> overwritten_pose_;
  uint64_t overwritten_sequence_ = 0;
  bool revertible_ = false;
  uint64_t accepted_ = 0;
  uint64_t last_sequence_ = 0;
  Clock::time_point last_active_;
  bool closed_ = false;
};

}  // namespace lidarcast::server
