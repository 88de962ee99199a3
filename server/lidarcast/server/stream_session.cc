#include "lidarcast/server/stream_session.h"

#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/rpc/grpc_status.h"
#include "lidarcast/server/structured_log.h"

namespace lidarcast::server {

StreamSession::StreamSession(ServiceState* state, grpc::CallbackServerContext* context)
    : state_(state), context_(context), write_watch_(state->write_watchdog().Watch(context)) {
  Pump();
}

void StreamSession::Pump() {
  std::optional<grpc::Status> finish;
  {
    absl::MutexLock lock(&mutex_);
    finish = PumpLocked();
  }
  if (finish) Finish(*finish);  // the reactor may be gone from here on
}

void StreamSession::OnReadDone(bool ok) {
  const Clock::time_point accepted = Clock::now();
  uint64_t slot = 0;
  {
    absl::MutexLock lock(&mutex_);
    if (!ok) {
      reading_ = false;
      reads_done_ = true;
    } else {
      slot = next_slot_++;
      answers_.emplace_back();
    }
  }
  if (!ok) {
    Pump();
    return;
  }
  // reading_ stays set while the scan is handled, so that no answer starts the next read into
  // request_ before HandleScan is done with it, and the stream cannot finish meanwhile.
  absl::Status fatal = HandleScan(slot, accepted);
  std::optional<grpc::Status> finish;
  {
    absl::MutexLock lock(&mutex_);
    reading_ = false;
    if (!fatal.ok() && !stream_error_) stream_error_ = fatal;
    finish = PumpLocked();
  }
  if (finish) Finish(*finish);
}

absl::Status StreamSession::HandleScan(uint64_t slot, Clock::time_point accepted) {
  const v1::Scan& scan = request_.scan();
  if (first_message_) {
    first_message_ = false;
    absl::StatusOr<SessionSettings> settings =
        state_->pipeline().ResolveSettings(request_.options());
    if (!settings.ok()) {
      AnswerError(slot, scan.sequence(), settings.status(), accepted);
      return settings.status();
    }
    settings_ = *settings;
    settings_.stream_owned = true;
  }
  {
    absl::MutexLock lock(&mutex_);
    ++in_flight_;  // the answer may come before Take returns
  }
  const uint64_t sequence = scan.sequence();
  ScanJob job;
  job.scan = &scan;
  job.settings = &settings_;
  job.context = context_;
  job.stream_session = &session_;
  job.accepted = accepted;
  job.cancelled = [this] { return cancelled_.load(); };
  job.done = [this, slot, sequence, accepted](absl::StatusOr<v1::Prediction> p) {
    if (p.ok()) {
      v1::StreamPredictResponse r;
      *r.mutable_prediction() = std::move(*p);
      Answer(slot, std::move(r), absl::StatusCode::kOk, accepted);
    } else {
      AnswerError(slot, sequence, p.status(), accepted);
    }
    WindowAnswered();  // the last touch of this reactor
  };
  absl::StatusOr<AcceptedScan> taken = state_->pipeline().Take(std::move(job));
  if (!taken.ok()) {
    AnswerError(slot, sequence, taken.status(), accepted);
  } else if (taken->scans_needed > 0) {
    v1::StreamPredictResponse r;
    FillWarmingUp(sequence, *taken, r.mutable_warming_up());
    Answer(slot, std::move(r), absl::StatusCode::kOk, accepted);
  }
  if (!taken.ok() || taken->scans_needed > 0) {
    absl::MutexLock lock(&mutex_);
    --in_flight_;  // reading_ holds the stream open: it cannot finish here
  }
  return absl::OkStatus();
}

void StreamSession::WindowAnswered() {
  std::optional<grpc::Status> finish;
  {
    absl::MutexLock lock(&mutex_);
    --in_flight_;
    finish = PumpLocked();
  }
  if (finish) Finish(*finish);
}

void StreamSession::AnswerError(uint64_t slot, uint64_t sequence, const absl::Status& status,
                                Clock::time_point accepted) {
  v1::StreamPredictResponse r;
  v1::ScanError* e = r.mutable_error();
  e->set_sequence(sequence);
  e->set_code(static_cast<int>(status.code()));
  e->set_message(std::string(status.message()));
  Answer(slot, std::move(r), status.code(), accepted);
}

// Answers come from the read path or from a window's callback, while reading_ or in_flight_
// holds the stream open, so they never finish it.
void StreamSession::Answer(uint64_t slot, v1::StreamPredictResponse response, absl::StatusCode code,
                           Clock::time_point accepted) {
  state_->metrics().RecordRequest("StreamPredict", rpc::StatusCodeName(code),
                                  std::chrono::duration<double>(Clock::now() - accepted).count());
  const auto bytes = static_cast<int64_t>(response.ByteSizeLong());
  state_->pipeline().AddUnwrittenBytes(bytes);
  std::optional<grpc::Status> finish;
  {
    absl::MutexLock lock(&mutex_);
    unwritten_bytes_ += bytes;
    answers_[slot - first_slot_] = std::move(response);
    finish = PumpLocked();
  }
  if (finish) Finish(*finish);
}

std::optional<grpc::Status> StreamSession::PumpLocked() {
  if (finished_) return std::nullopt;
  const bool cancelled = cancelled_.load();
  if (!writing_ && !cancelled && !answers_.empty() && answers_.front().has_value()) {
    writing_response_ = std::move(*answers_.front());
    answers_.pop_front();
    ++first_slot_;
    writing_ = true;
    writing_bytes_ = static_cast<int64_t>(writing_response_.ByteSizeLong());
    write_watch_->WriteStarted(Clock::now());
    StartWrite(&writing_response_);
  }
  const bool stop_reading = reads_done_ || cancelled || stream_error_.has_value();
  if (!reading_ && !stop_reading &&
      static_cast<int>(answers_.size()) < state_->options().max_unanswered_per_stream &&
      unwritten_bytes_ < state_->options().max_unwritten_bytes_per_stream) {
    reading_ = true;
    StartRead(&request_);
  }
  const bool all_answered = answers_.empty() || cancelled;
  if ((stop_reading || cancelled) && !reading_ && !writing_ && in_flight_ == 0 && all_answered) {
    finished_ = true;
    if (cancelled) return grpc::Status(grpc::StatusCode::CANCELLED, "the stream was cancelled");
    return stream_error_ ? rpc::ToGrpcStatus(*stream_error_) : grpc::Status::OK;
  }
  return std::nullopt;
}

void StreamSession::OnWriteDone(bool ok) {
  {
    absl::MutexLock lock(&mutex_);
    write_watch_->WriteDone();
    writing_ = false;
    unwritten_bytes_ -= writing_bytes_;
    state_->pipeline().AddUnwrittenBytes(-writing_bytes_);
    writing_bytes_ = 0;
    if (!ok) cancelled_ = true;  // the client is gone: nothing more can be written
  }
  Pump();
}

void StreamSession::OnCancel() {
  cancelled_ = true;
  Pump();
}

void StreamSession::OnDone() {
  write_watch_->Detach();
  {
    absl::MutexLock lock(&mutex_);  // answers never written (a cancelled stream)
    state_->pipeline().AddUnwrittenBytes(-unwritten_bytes_);
  }
  if (session_ != nullptr) {
    state_->sessions().Remove(session_->sensor_id(), session_.get());
    state_->session_log().Ended(session_->sensor_id(), "session_ended",
                                static_cast<int64_t>(session_->scans_accepted()));
  }
  delete this;
}

}  // namespace lidarcast::server
