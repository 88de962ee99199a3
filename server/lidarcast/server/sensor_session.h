// One sensor's recent past: a ring buffer of its last P range images, stored as uint16 codes of
// the wire format (2 bytes a pixel: 1.3 MB at 64 x 2048 x 5), and the options it is served with.
// With an odometry projector, the session also keeps the sensor's own odometry (ScanOdometry):
// every scan is registered once, as it is accepted, against a local map of the scans before it,
// and a window whose scans lack the client's poses is placed by those.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "lidarcast/geometry/pose.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/geometry/scan_odometry.h"
#include "lidarcast/predict/predictor.h"
#include "lidarcast/server/clock.h"
#include "lidarcast/server/scan_gap.h"

namespace lidarcast::server {

struct WorkItem;

// What a session does when scans go missing (lidarcast.v1.GapPolicy).
enum class GapPolicy { kRewarm = 0, kFill = 1 };

struct SessionSettings {
  std::string predictor = "model";
  // The network's model and version ("" and 0: the served model's default, followed to each
  // new version); see SessionOptions.model.
  std::string model;
  int64_t model_version = 0;
  // Which of the server's models (ModelRegistry::model) the session's scans are for: its sensor
  // geometry, window, baselines and network versions. 0: the default model.
  int model_index = 0;
  int prediction_encoding = 1;  // lidarcast.v1.PredictionEncoding
  bool latest_wins = false;
  bool stream_owned = false;  // a stream's session lives as long as the stream, never idles out
  // Who opened the session: the caller's authenticated identity ("" when auth is off). Only the
  // same identity may feed, take over or close it.
  std::string owner;
  // A scan's sequence number may be at most this far above the last accepted one.
  uint64_t max_sequence_jump = 1000000;
  GapPolicy gap_policy = GapPolicy::kRewarm;
  int64_t period_us = 100000;
  double gap_tolerance = 0.2;              // of a period
  const TimeSource* time = &SteadyTime();  // when the session was last active
};

// What Accept did with a scan.
struct AcceptedScan {
  int scans_needed = 0;   // further scans before a window is complete; 0: *window is filled
  int filled_inputs = 0;  // of the window: scans that stand in for lost ones
  // The gap found just before this scan (scans lost, what was wrong); 0 and "" when none.
  int64_t missing_scans = 0;
  std::string gap;
  bool window_restarted = false;    // the gap was not filled: the window starts again here
  double registration_seconds = 0;  // the session odometry's registration of the scan
  double window_seconds = 0;        // the window's range images and poses, when it was filled
};

class SensorSession {
 public:
  // odometry_projector (which must outlive the session): re-projects the scans for the session's
  // odometry; nullptr: no odometry (windows without the client's poses carry none).
  SensorSession(std::string sensor_id, int past_frames, int pixels, SessionSettings settings,
                const RangeProjector* odometry_projector = nullptr);

  const std::string& sensor_id() const { return sensor_id_; }
  const SessionSettings& settings() const { return settings_; }
  // True the first time it is called: the session's first scan unlike its model's sensor, the
  // one that is logged.
  bool FirstSensorMismatch() { return !sensor_mismatch_seen_.exchange(true); }

  // Appends a scan's ranges (-1 invalid) if its sequence number is above the last accepted one;
  // otherwise the session is left unchanged and the status says why. A gap before the scan
  // (scan_gap.h) restarts the window or, with GapPolicy::kFill, fills it. When P consecutive
  // scans are in, *window receives them, oldest first, and their poses when every one of them had
  // a pose (in one step, so that concurrent callers each get the window of their own scan), else
  // the session odometry's poses when it placed every one of them (across a restart of it, a
  // gap it cannot bridge or a lost track, joined by the constant-motion guess).
  absl::StatusOr<AcceptedScan> Accept(uint64_t sequence, int64_t timestamp_us,
                                      const std::vector<float>& ranges,
                                      const std::optional<Pose>& pose, PredictorInput* window);

  // The session's answer for `sequence` (its F predicted frames as wire codes), from which
  // GapPolicy::kFill fills the scans that are lost after it. Older answers than the one kept
  // are ignored.
  void RememberPrediction(uint64_t sequence, std::vector<std::vector<uint16_t>> frames);

  // Takes back the scan of `sequence` (and what it filled) when it is still the last one accepted
  // (its window was refused by a full queue or missed its deadline before it was computed), so
  // that the client's retry of the same scan is accepted. False when a newer scan came since or
  // it was not accepted.
  bool Revert(uint64_t sequence);

  // Windows of this sensor queued or computing: a reservation per window, refused at `max`, so
  // that one sensor cannot fill the shared queue.
  bool TryReserveWindow(int max);
  void ReleaseWindow() { queued_windows_.fetch_sub(1); }
  int queued_windows() const { return queued_windows_.load(); }
  // Latest wins: the session's newest window that may still be queued, for the next one to
  // withdraw; returns the one it replaces, null once that was answered. The session holds it
  // weakly: a window's callback holds its session.
  std::shared_ptr<WorkItem> ExchangeLatestWindow(const std::shared_ptr<WorkItem>& item);

  uint64_t scans_accepted() const;
  Clock::time_point last_active() const;
  // A closed session accepts nothing more (its sensor was closed, expired or taken over).
  void Close();
  bool closed() const;

 private:
  struct Frame {
    std::vector<uint16_t> codes;  // wire codes, empty for a filled scan with no prediction
    std::optional<Pose> pose;
    bool filled = false;
    std::optional<Pose> odometry_pose;  // where the session odometry placed the scan
    uint64_t odometry_run = 0;          // which run of the odometry (restarts begin a new one)
  };
  // Where the odometry placed a scan and the lost ones before it (the filled frames).
  struct Placement {
    std::vector<Pose> filled;
    uint64_t filled_run = 0;  // the filled frames' run: the one before, where the scan restarted it
    Pose pose = Pose::Identity();
    uint64_t run = 0;
  };
  // The scan's placement; `gap` is the gap Accept will find before it, after `last_sequence`
  // (`first`: the session's first scan). Remembers the last scan's
  // placement, so that the same scan accepted again after a Revert is not registered twice.
  std::optional<Placement> Place(uint64_t sequence, const std::vector<float>& ranges,
                                 const ScanGap& gap, bool first, uint64_t last_sequence)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(accept_mutex_);
  // A scan with the client's pose: not registered, and the odometry starts over at the next scan.
  std::optional<Placement> NoPlacement() ABSL_EXCLUSIVE_LOCKS_REQUIRED(accept_mutex_);
  absl::Status CheckLocked(uint64_t sequence, const std::vector<float>& ranges) const;
  ScanGap GapLocked(uint64_t sequence, int64_t timestamp_us) const;
  // What one Accept changed, for Revert.
  struct Undo {
    std::vector<std::pair<int, Frame>> overwritten;  // ring slot, its frame before
    uint64_t written = 0, run = 0, accepted = 0, last_sequence = 0;
    int64_t last_timestamp_us = 0;
    std::optional<Pose> last_pose;
  };

  void WriteLocked(Frame frame, Undo* undo);
  // The frame that stands in for lost scan `sequence`, `k` of the `missing` after the last one.
  Frame FilledLocked(uint64_t sequence, int64_t k, int64_t missing,
                     const std::optional<Pose>& next_pose) const;
  PredictorInput WindowLocked(int* filled) const;

  const std::string sensor_id_;
  std::atomic<bool> sensor_mismatch_seen_{false};
  const int past_frames_;
  const int pixels_;
  const SessionSettings settings_;
  std::atomic<int> queued_windows_{0};
  const RangeProjector* const odometry_projector_;
  // Held by Accept and Revert (before mutex_), so that one scan at a time is placed and accepted;
  // the registration runs under it alone, never blocking what needs only mutex_ (the batcher's
  // callbacks, the housekeeping's idle check).
  absl::Mutex accept_mutex_;
  std::unique_ptr<ScanOdometry> odometry_ ABSL_GUARDED_BY(accept_mutex_);
  uint64_t odometry_run_ ABSL_GUARDED_BY(accept_mutex_) = 1;
  uint64_t placed_sequence_ ABSL_GUARDED_BY(accept_mutex_) = 0;  // 0: none yet
  Placement placed_ ABSL_GUARDED_BY(accept_mutex_);
  mutable std::mutex mutex_;
  std::vector<Frame> ring_;  // past_frames_ slots, the newest at (written_ - 1) % past_frames_
  uint64_t written_ = 0;     // frames written to the ring, filled ones included
  uint64_t run_ = 0;         // consecutive frames ending with the newest, at most past_frames_
  std::optional<Undo> undo_;
  uint64_t accepted_ = 0;  // scans the sensor sent
  uint64_t last_sequence_ = 0;
  int64_t last_timestamp_us_ = 0;
  std::optional<Pose> last_pose_;
  // The latest answer's frames (GapPolicy::kFill only) and the scan it answered.
  std::vector<std::vector<uint16_t>> predicted_;
  uint64_t predicted_sequence_ = 0;
  Clock::time_point last_active_;
  bool closed_ = false;
  std::weak_ptr<WorkItem> latest_window_;
};

}  // namespace lidarcast::server
