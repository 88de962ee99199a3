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
    absl::StatusOr<SessionSettings> settings = state_->ResolveSettings(request_.options());
    if (!settings.ok()) {
      AnswerError(slot, scan.sequence(), settings.status(), accepted);
      return settings.status();
    }
    settings_ = *settings;
    settings_.stream_owned = true;
  }
  absl::StatusOr<DecodedScan> decoded = state_->Decode(scan, settings_);
  if (!decoded.ok()) {
    AnswerError(slot, scan.sequence(), decoded.status(), accepted);
    return absl::OkStatus();
  }
  if (absl::Status s = EnsureSession(scan); !s.ok()) {
    AnswerError(slot, scan.sequence(), s, accepted);
    return absl::OkStatus();
  }
  state_->LogSensorMismatch(*session_, *decoded);
  PredictorInput window;
  absl::StatusOr<AcceptedScan> result = session_->Accept(scan.sequence(), scan.timestamp_us(),
                                                         decoded->ranges, decoded->pose, &window);
  if (result.ok()) state_->RecordAccepted(*result);
  if (!result.ok()) {
    AnswerError(slot, scan.sequence(), result.status(), accepted);
  } else if (result->scans_needed > 0) {
    v1::StreamPredictResponse r;
    FillWarmingUp(scan.sequence(), *result, r.mutable_warming_up());
    Answer(slot, std::move(r), absl::StatusCode::kOk, accepted);
  } else {
    SubmitWindow(slot, std::move(window), scan, result->filled_inputs,
                 std::move(decoded->mismatches), accepted);
  }
  return absl::OkStatus();
}

absl::Status StreamSession::EnsureSession(const v1::Scan& scan) {
  if (session_ != nullptr) {
    if (scan.sensor_id() != session_->sensor_id()) {
      return absl::InvalidArgumentError(absl::StrCat("this stream is the session of sensor '",
                                                     session_->sensor_id(), "', not '",
                                                     scan.sensor_id(), "'"));
    }
    return absl::OkStatus();
  }
  LIDARCAST_ASSIGN_OR_RETURN(std::string identity, state_->Authorize(*context_, scan.sensor_id()));
  settings_.owner = identity;
  auto session = state_->NewSession(scan.sensor_id(), settings_);
  LIDARCAST_RETURN_IF_ERROR(state_->sessions().Replace(session));
  session_ = std::move(session);
  state_->SessionOpened(*session_, "StreamPredict");
  return absl::OkStatus();
}

void StreamSession::SubmitWindow(uint64_t slot, PredictorInput window, const v1::Scan& scan,
                                 int filled_inputs, std::vector<SensorMismatch> mismatches,
                                 Clock::time_point accepted) {
  Clock::time_point deadline = SteadyDeadline(context_->deadline());
  if (state_->options().stream_scan_timeout_ms > 0) {
    deadline = std::min(
        deadline, accepted + std::chrono::milliseconds(state_->options().stream_scan_timeout_ms));
  }
  const uint64_t sequence = scan.sequence();
  if (state_->unwritten_bytes() > state_->options().max_unwritten_bytes) {
    state_->metrics().RecordDropped("unwritten_budget");
    AnswerError(slot, sequence,
                absl::ResourceExhaustedError(absl::StrCat(
                    "the server holds ", state_->unwritten_bytes() >> 20,
                    " MB of answers its clients have not read yet (budget ",
                    state_->options().max_unwritten_bytes >> 20, " MB); scan not computed")),
                accepted);
    return;
  }
  // Latest wins: the older queued window is withdrawn before the newer one is submitted, so
  // that under a full queue the newer one takes its place.
  std::shared_ptr<WorkItem> superseded;
  uint64_t superseded_slot = 0, superseded_sequence = 0;
  Clock::time_point superseded_accepted;
  {
    absl::MutexLock lock(&mutex_);
    if (settings_.latest_wins && pending_ && state_->batcher().Withdraw(pending_)) {
      session_->ReleaseWindow();  // a withdrawn window is never answered by the batcher
      superseded = std::move(pending_);
      superseded_slot = pending_slot_;
      superseded_sequence = pending_sequence_;
      superseded_accepted = pending_accepted_;
      --in_flight_;
    }
    pending_ = nullptr;
    ++in_flight_;
  }
  if (superseded) {
    state_->metrics().RecordDropped("superseded");
    AnswerError(superseded_slot, superseded_sequence,
                absl::AbortedError(absl::StrCat("superseded by the newer scan ", sequence,
                                                " before it was computed (latest wins)")),
                superseded_accepted);
  }
  absl::StatusOr<std::shared_ptr<WorkItem>> item = state_->SubmitWindow(
      std::move(window), settings_,
      {scan.sensor_id(), sequence, scan.timestamp_us(), settings_.period_us, filled_inputs,
       std::move(mismatches)},
      accepted, deadline, [this] { return cancelled_.load(); },
      [this, slot, sequence, accepted](absl::StatusOr<v1::Prediction> p) {
        if (p.ok()) {
          v1::StreamPredictResponse r;
          *r.mutable_prediction() = std::move(*p);
          Answer(slot, std::move(r), absl::StatusCode::kOk, accepted);
        } else {
          AnswerError(slot, sequence, p.status(), accepted);
        }
        std::optional<grpc::Status> finish;
        {
          absl::MutexLock lock(&mutex_);
          --in_flight_;
          finish = PumpLocked();
        }
        if (finish) Finish(*finish);  // the last touch of this reactor
      },
      session_);
  {
    absl::MutexLock lock(&mutex_);
    if (!item.ok()) {
      --in_flight_;
    } else if (settings_.latest_wins) {
      pending_ = *item;
      pending_slot_ = slot;
      pending_sequence_ = sequence;
      pending_accepted_ = accepted;
    }
  }
  // A refused window's scan stays in the stream's history (unlike PredictNext, whose failed call
  // leaves no trace for its retry): a stream goes on with its next scan, which needs it.
  if (!item.ok()) AnswerError(slot, sequence, item.status(), accepted);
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
  state_->AddUnwrittenBytes(bytes);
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
    state_->AddUnwrittenBytes(-writing_bytes_);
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
    state_->AddUnwrittenBytes(-unwritten_bytes_);
  }
  if (session_ != nullptr) {
    state_->sessions().Remove(session_->sensor_id(), session_.get());
    state_->SessionEnded(session_->sensor_id(), "session_ended",
                         static_cast<int64_t>(session_->scans_accepted()));
  }
  delete this;
}

}  // namespace lidarcast::server
