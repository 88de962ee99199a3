// One StreamPredict call: one sensor's session for the life of the stream. Every scan read gets
// exactly one answer (prediction, warming-up or error), written in the order of the scans even
// when predictions finish out of order; the stream finishes once the client has stopped sending
// and every answer is written (or at once, after in-flight work returns, when cancelled).
//
// Lifetime: gRPC deletes the reactor (OnDone) on its own thread once Finish is called and every
// operation has completed, so Finish is decided under mutex_ but called after it is released,
// and nothing of the reactor is touched after Finish.
#pragma once

#include <atomic>
#include <deque>
#include <memory>
#include <optional>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "lidarcast/server/service_state.h"
#include "lidarcast/v1/lidarcast.grpc.pb.h"

namespace lidarcast::server {

class StreamSession final
    : public grpc::ServerBidiReactor<v1::StreamPredictRequest, v1::StreamPredictResponse> {
 public:
  StreamSession(ServiceState* state, grpc::CallbackServerContext* context);

  void OnReadDone(bool ok) override;
  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  // Handles request_; returns a status only for faults that end the whole stream.
  absl::Status HandleScan(uint64_t slot, Clock::time_point accepted);
  // A window's answer is in: the stream may finish now.
  void WindowAnswered() ABSL_LOCKS_EXCLUDED(mutex_);
  void AnswerError(uint64_t slot, uint64_t sequence, const absl::Status& status,
                   Clock::time_point accepted);
  void Answer(uint64_t slot, v1::StreamPredictResponse response, absl::StatusCode code,
              Clock::time_point accepted);
  // With mutex_ held: starts the next write or read when due; returns the status to Finish with
  // once the stream is over (the caller calls Finish after releasing mutex_, and then returns).
  std::optional<grpc::Status> PumpLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);
  // Pumps under mutex_, and finishes after releasing it when due.
  void Pump() ABSL_LOCKS_EXCLUDED(mutex_);

  ServiceState* const state_;
  grpc::CallbackServerContext* const context_;
  v1::StreamPredictRequest request_;
  std::atomic<bool> cancelled_{false};

  absl::Mutex mutex_;
  // slot first_slot_ first
  std::deque<std::optional<v1::StreamPredictResponse>> answers_ ABSL_GUARDED_BY(mutex_);
  uint64_t first_slot_ ABSL_GUARDED_BY(mutex_) = 0;
  uint64_t next_slot_ ABSL_GUARDED_BY(mutex_) = 0;
  v1::StreamPredictResponse writing_response_ ABSL_GUARDED_BY(mutex_);
  bool writing_ ABSL_GUARDED_BY(mutex_) = false;
  bool reading_ ABSL_GUARDED_BY(mutex_) = false;
  bool reads_done_ ABSL_GUARDED_BY(mutex_) = false;
  bool finished_ ABSL_GUARDED_BY(mutex_) = false;
  std::optional<absl::Status> stream_error_ ABSL_GUARDED_BY(mutex_);
  int in_flight_ ABSL_GUARDED_BY(mutex_) = 0;  // windows in the pipeline
  // Bytes of the answers in answers_ and of writing_response_, and of writing_response_ alone.
  int64_t unwritten_bytes_ ABSL_GUARDED_BY(mutex_) = 0;
  int64_t writing_bytes_ ABSL_GUARDED_BY(mutex_) = 0;
  const std::shared_ptr<WriteWatch> write_watch_;
  // Used only by the read path (one read at a time: reading_ stays set while a scan is handled).
  bool first_message_ = true;
  SessionSettings settings_;
  std::shared_ptr<SensorSession> session_;
};

}  // namespace lidarcast::server
