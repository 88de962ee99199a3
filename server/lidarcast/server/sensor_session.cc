#include "lidarcast/server/sensor_session.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>

#include "absl/strings/str_cat.h"
#include "lidarcast/io/wire_format.h"
#include "lidarcast/server/scan_gap.h"

namespace lidarcast::server {
namespace {

// The pose a fraction `t` of the way from `a` to `b` (translation and rotation interpolated).
Pose Interpolate(const Pose& a, const Pose& b, double t) {
  const Eigen::Quaterniond qa(a.rotation()), qb(b.rotation());
  Pose out = Pose::Identity();
  out.linear() = qa.slerp(t, qb).toRotationMatrix();
  out.translation() = (1.0 - t) * a.translation() + t * b.translation();
  return out;
}

}  // namespace

SensorSession::SensorSession(std::string sensor_id, int past_frames, int pixels,
                             SessionSettings settings, const RangeProjector* odometry_projector)
    : sensor_id_(std::move(sensor_id)),
      past_frames_(past_frames),
      pixels_(pixels),
      settings_(std::move(settings)),
      odometry_projector_(odometry_projector),
      ring_(past_frames),
      last_active_(settings_.time->Now()) {
  // One thread: the accepting one (a registration's iterations would each start helper threads).
  if (odometry_projector_ != nullptr) odometry_ = std::make_unique<ScanOdometry>();
}

absl::Status SensorSession::CheckLocked(uint64_t sequence, const std::vector<float>& ranges) const {
  if (closed_) {
    return absl::FailedPreconditionError(
        absl::StrCat("the session of sensor '", sensor_id_, "' is closed"));
  }
  if (static_cast<int>(ranges.size()) != pixels_) {
    return absl::InternalError("range image of the wrong size for the session");
  }
  if (accepted_ > 0 && sequence == last_sequence_) {
    // A client's retry of a call whose answer it lost (see Client::PredictNext).
    return absl::AlreadyExistsError(absl::StrCat("scan ", sequence, " of sensor '", sensor_id_,
                                                 "' is a duplicate: it is the last accepted scan"));
  }
  if (accepted_ > 0 && sequence < last_sequence_) {
    return absl::InvalidArgumentError(absl::StrCat("scan ", sequence, " of sensor '", sensor_id_,
                                                   "' is out of order: the last ",
                                                   "accepted scan is ", last_sequence_));
  }
  if (accepted_ > 0 && sequence - last_sequence_ > settings_.max_sequence_jump) {
    return absl::InvalidArgumentError(
        absl::StrCat("scan ", sequence, " of sensor '", sensor_id_, "' jumps more than ",
                     settings_.max_sequence_jump, " sequence numbers past the last accepted scan ",
                     last_sequence_));
  }
  return absl::OkStatus();
}

ScanGap SensorSession::GapLocked(uint64_t sequence, int64_t timestamp_us) const {
  if (accepted_ == 0) return {};
  return FindGap(last_sequence_, last_timestamp_us_, sequence, timestamp_us, settings_.period_us,
                 settings_.gap_tolerance);
}

std::optional<SensorSession::Placement> SensorSession::Place(uint64_t sequence,
                                                             const std::vector<float>& ranges,
                                                             const ScanGap& gap, bool first,
                                                             uint64_t last_sequence) {
  if (odometry_ == nullptr) return std::nullopt;
  if (placed_sequence_ != 0 && sequence == placed_sequence_) return placed_;  // after a Revert
  // The odometry bridges lost scans with its constant-motion guess as long as the window could
  // be filled; past that, where time went back, or where it holds a reverted scan that the client
  // did not send again, it starts over.
  const bool ahead = !first && placed_sequence_ > last_sequence;
  const bool restart =
      first || ahead || (gap.found && (!gap.fillable || gap.missing >= past_frames_));
  if (restart && odometry_->frames() > 0) {
    odometry_->Reset();
    ++odometry_run_;
  }
  Placement placed;
  placed.filled_run = odometry_run_;
  if (gap.found && !restart) {
    for (int64_t k = 0; k < gap.missing; ++k) placed.filled.push_back(odometry_->Register({}).pose);
  }
  const OdometryStep step = odometry_->Register(odometry_projector_->Reproject(ranges));
  if (step.restarted) ++odometry_run_;  // the filled frames belong to the run before
  placed.pose = step.pose;
  placed.run = odometry_run_;
  placed_sequence_ = sequence;
  placed_ = placed;
  return placed;
}

std::optional<SensorSession::Placement> SensorSession::NoPlacement() {
  if (odometry_ != nullptr && odometry_->frames() > 0) {
    odometry_->Reset();
    ++odometry_run_;
  }
  placed_sequence_ = 0;
  return std::nullopt;
}

absl::StatusOr<AcceptedScan> SensorSession::Accept(uint64_t sequence, int64_t timestamp_us,
                                                   const std::vector<float>& ranges,
                                                   const std::optional<Pose>& pose,
                                                   PredictorInput* window) {
  absl::MutexLock accepting(&accept_mutex_);
  ScanGap gap;
  bool first = false;
  uint64_t last_sequence = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (absl::Status checked = CheckLocked(sequence, ranges); !checked.ok()) return checked;
    gap = GapLocked(sequence, timestamp_us);
    first = accepted_ == 0;
    last_sequence = last_sequence_;
  }
  // Registered without mutex_; accept_mutex_ keeps every other Accept and Revert out meanwhile.
  // A scan with the client's pose needs no odometry; the odometry starts over at the next one
  // without.
  const auto registering = std::chrono::steady_clock::now();
  const std::optional<Placement> placed =
      pose ? NoPlacement() : Place(sequence, ranges, gap, first, last_sequence);
  const auto registered = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> lock(mutex_);
  if (absl::Status checked = CheckLocked(sequence, ranges); !checked.ok()) return checked;
  Undo undo{{}, written_, run_, accepted_, last_sequence_, last_timestamp_us_, last_pose_};
  AcceptedScan result;
  if (placed) {
    result.registration_seconds = std::chrono::duration<double>(registered - registering).count();
  }
  if (gap.found) {
    result.missing_scans = gap.missing;
    result.gap = gap.why;
    if (settings_.gap_policy == GapPolicy::kFill && gap.fillable && gap.missing < past_frames_) {
      for (int64_t k = 1; k <= gap.missing; ++k) {
        Frame filled = FilledLocked(last_sequence_ + k, k, gap.missing, pose);
        if (placed && static_cast<size_t>(k) <= placed->filled.size()) {
          filled.odometry_pose = placed->filled[k - 1];
          filled.odometry_run = placed->filled_run;
        }
        WriteLocked(std::move(filled), &undo);
      }
    } else {
      run_ = 0;
      result.window_restarted = true;
    }
  }
  Frame frame{QuantizeRanges(ranges), pose, false, std::nullopt, 0};
  if (placed) {
    frame.odometry_pose = placed->pose;
    frame.odometry_run = placed->run;
  }
  WriteLocked(std::move(frame), &undo);
  ++accepted_;
  last_sequence_ = sequence;
  last_timestamp_us_ = timestamp_us;
  last_pose_ = pose;
  last_active_ = settings_.time->Now();
  undo_ = std::move(undo);
  if (run_ < static_cast<uint64_t>(past_frames_)) {
    result.scans_needed = past_frames_ - static_cast<int>(run_);
    return result;
  }
  const auto assembling = std::chrono::steady_clock::now();
  *window = WindowLocked(&result.filled_inputs);
  result.window_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - assembling).count();
  return result;
}

void SensorSession::WriteLocked(Frame frame, Undo* undo) {
  const int slot = static_cast<int>(written_ % past_frames_);
  undo->overwritten.emplace_back(slot, std::move(ring_[slot]));
  ring_[slot] = std::move(frame);
  ++written_;
  run_ = std::min<uint64_t>(run_ + 1, past_frames_);
}

SensorSession::Frame SensorSession::FilledLocked(uint64_t sequence, int64_t k, int64_t missing,
                                                 const std::optional<Pose>& next_pose) const {
  Frame frame;
  frame.filled = true;
  if (predicted_sequence_ > 0 && sequence > predicted_sequence_ &&
      sequence - predicted_sequence_ <= predicted_.size()) {
    frame.codes = predicted_[sequence - predicted_sequence_ - 1];
  }
  if (last_pose_ && next_pose) {
    frame.pose = Interpolate(*last_pose_, *next_pose, static_cast<double>(k) / (missing + 1));
  }
  return frame;
}

PredictorInput SensorSession::WindowLocked(int* filled) const {
  PredictorInput in;
  bool all_poses = true;
  *filled = 0;
  for (int i = 0; i < past_frames_; ++i) {
    const Frame& frame = ring_[(written_ + i) % past_frames_];
    // A filled scan without a prediction is an empty one: no point anywhere.
    std::vector<float> image(pixels_, -1.0f);
    if (!frame.codes.empty()) {
      for (int p = 0; p < pixels_; ++p) image[p] = DequantizeRange(frame.codes[p]);
    }
    in.past_ranges.push_back(std::move(image));
    all_poses = all_poses && frame.pose.has_value();
    *filled += frame.filled ? 1 : 0;
  }
  if (all_poses) {
    for (int i = 0; i < past_frames_; ++i) {
      in.past_poses.push_back(*ring_[(written_ + i) % past_frames_].pose);
    }
    return in;
  }
  // The session odometry's poses, when it placed every frame. Where it started over within the
  // window, the frames of the run before keep their motions among themselves and are joined to
  // the next run by that run's newest motion (identity if it has none): placing them costs
  // nothing, registering the window within itself (the predictor's fallback) a registration
  // per frame.
  std::vector<const Frame*> frames;
  for (int i = 0; i < past_frames_; ++i) {
    frames.push_back(&ring_[(written_ + i) % past_frames_]);
    if (!frames.back()->odometry_pose) return in;
  }
  in.past_poses.assign(past_frames_, Pose::Identity());
  in.past_poses.back() = *frames.back()->odometry_pose;
  Pose to_newest_run = Pose::Identity();  // from the run of frame i + 1 to the newest run's frame
  for (int i = past_frames_ - 2; i >= 0; --i) {
    const Frame& frame = *frames[i];
    const Frame& next = *frames[i + 1];
    if (frame.odometry_run != next.odometry_run) {
      Pose motion = Pose::Identity();  // frame i's run's newest motion, taken as i to i + 1
      if (i > 0 && frames[i - 1]->odometry_run == frame.odometry_run) {
        motion = frames[i - 1]->odometry_pose->inverse() * *frame.odometry_pose;
      }
      to_newest_run = in.past_poses[i + 1] * motion.inverse() * frame.odometry_pose->inverse();
    }
    in.past_poses[i] = to_newest_run * *frame.odometry_pose;
  }
  return in;
}

void SensorSession::RememberPrediction(uint64_t sequence,
                                       std::vector<std::vector<uint16_t>> frames) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (sequence < predicted_sequence_) return;
  for (const std::vector<uint16_t>& f : frames) {
    if (static_cast<int>(f.size()) != pixels_) return;
  }
  predicted_ = std::move(frames);
  predicted_sequence_ = sequence;
}

bool SensorSession::TryReserveWindow(int max) {
  int n = queued_windows_.load();
  while (n < max) {
    if (queued_windows_.compare_exchange_weak(n, n + 1)) return true;
  }
  return false;
}

bool SensorSession::Revert(uint64_t sequence) {
  // The odometry keeps the scan: a retry of it is placed where it was (Place).
  absl::MutexLock accepting(&accept_mutex_);
  std::lock_guard<std::mutex> lock(mutex_);
  if (!undo_ || accepted_ == 0 || last_sequence_ != sequence) return false;
  for (auto it = undo_->overwritten.rbegin(); it != undo_->overwritten.rend(); ++it) {
    ring_[it->first] = std::move(it->second);
  }
  written_ = undo_->written;
  run_ = undo_->run;
  accepted_ = undo_->accepted;
  last_sequence_ = undo_->last_sequence;
  last_timestamp_us_ = undo_->last_timestamp_us;
  last_pose_ = undo_->last_pose;
  undo_.reset();
  return true;
}

std::shared_ptr<WorkItem> SensorSession::ExchangeLatestWindow(
    const std::shared_ptr<WorkItem>& item) {
  std::lock_guard<std::mutex> lock(mutex_);
  std::shared_ptr<WorkItem> before = latest_window_.lock();
  latest_window_ = item;
  return before;
}

uint64_t SensorSession::scans_accepted() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return accepted_;
}

Clock::time_point SensorSession::last_active() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_active_;
}

void SensorSession::Close() {
  std::lock_guard<std::mutex> lock(mutex_);
  closed_ = true;
}

bool SensorSession::closed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return closed_;
}

}  // namespace lidarcast::server
