// One StreamPredict call: one sensor's session for the life of the stream. Every scan read gets
// exactly one answer (prediction, warming-up or error), written in the order of the scans even
// when predictions finish out of order; the stream finishes once the client has stopped sending
// and every answer is written (or at once, after in-flight work returns, when cancelled).
#pragma once

#include <atomic>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>

#include "lidarcast/v1/lidarcast.grpc.pb.h"
#include "service_state.h"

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
  absl::Status EnsureSession(const v1::Scan& scan);
  void SubmitWindow(uint64_t slot, PredictorInput window, const v1::Scan& scan,
                    Clock::time_point accepted);
  void AnswerError(uint64_t slot, uint64_t sequence, const absl::Status& status,
                   Clock::time_point accepted);
  void Answer(uint64_t slot, v1::StreamPredictResponse response, absl::StatusCode code,
              Clock::time_point accepted);
  // With mutex_ held: start the next write, the next read or the finish when due.
  void PumpLocked();

  ServiceState* const state_;
  grpc::CallbackServerContext* const context_;
  v1::StreamPredictRequest request_;
  std::atomic<bool> cancelled_{false};

  std::mutex mutex_;
  std::deque<std::optional<v1::StreamPredictResponse>> answers_;  // slot first_slot_ first
  uint64_t first_slot_ = 0;
  uint64_t next_slot_ = 0;
  v1::StreamPredictResponse writing_response_;
  bool writing_ = false;
  bool reading_ = false;
  bool reads_done_ = false;
  bool finished_ = false;
  std::optional<absl::Status> stream_error_;
  int in_flight_ = 0;  // windows in the batcher
  bool first_message_ = true;
  SessionSettings settings_;
  std::shared_ptr<SensorSession> session_;
  // The newest window still queued, for latest-wins.
  std::shared_ptr<WorkItem> pending_;
  uint64_t pending_slot_ = 0;
  uint64_t pending_sequence_ = 0;
  Clock::time_point pending_accepted_;
};

}  // namespace lidarcast::server
