// One way for a scan through the server, whichever call brought it: decoded into its model's
// range image and checked against the model's sensor, its caller authorised, accepted into its
// sensor's session, and once the session's window is complete queued in the batcher; the answer
// is encoded on the batcher's thread and handed to the caller's callback. StreamPredict and
// PredictNext call Take once per scan, Predict calls TakeWindow once per window.
#pragma once

#include <grpcpp/server_context.h>

#include <atomic>
#include <functional>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "lidarcast/server/authoriser.h"
#include "lidarcast/server/batcher.h"
#include "lidarcast/server/heap_release.h"
#include "lidarcast/server/model_registry.h"
#include "lidarcast/server/scan_codec.h"
#include "lidarcast/server/sensor_session.h"
#include "lidarcast/server/server_metrics.h"
#include "lidarcast/server/service_options.h"
#include "lidarcast/server/session_log.h"
#include "lidarcast/server/session_store.h"
#include "lidarcast/v1/lidarcast.pb.h"

namespace lidarcast::server {

// The encoded prediction of a window, or why there is none.
using PredictionCallback = std::function<void(absl::StatusOr<v1::Prediction>)>;

// One scan of a stream or of a PredictNext call.
struct ScanJob {
  const v1::Scan* scan = nullptr;
  // A stream's session settings (from its first message), or PredictNext's options, resolved
  // for each call: exactly one of the two.
  const SessionSettings* settings = nullptr;
  const v1::SessionOptions* options = nullptr;
  const grpc::ServerContextBase* context = nullptr;  // the caller's identity and deadline
  // A stream's session: null until its first scan opens it (then set here). Absent for
  // PredictNext, whose session is its sensor's in the session store.
  std::shared_ptr<SensorSession>* stream_session = nullptr;
  Clock::time_point accepted;
  std::function<bool()> cancelled;
  // Called exactly once when Take returns a complete window, maybe before Take returns and
  // maybe on a batcher thread; never otherwise.
  PredictionCallback done;
};

class ScanPipeline {
 public:
  ScanPipeline(const ServiceOptions& options, const ModelRegistry* models,
               const Authoriser* authoriser, SessionStore* sessions, SessionLog* session_log,
               Batcher* batcher, HeapRelease* heap_release, ServerMetrics* metrics)
      : options_(options),
        models_(models),
        authoriser_(authoriser),
        sessions_(sessions),
        session_log_(session_log),
        batcher_(batcher),
        heap_release_(heap_release),
        metrics_(metrics) {}

  // A session's settings from the options of a stream's first message or of a unary call.
  absl::StatusOr<SessionSettings> ResolveSettings(const v1::SessionOptions& options) const;

  // Takes a scan into its session. scans_needed > 0: the window is not complete (nothing is
  // queued); 0: its window is queued and `done` will be called. On an error nothing is queued
  // and `done` is never called. A PredictNext scan whose window the queue refused or that missed
  // its deadline leaves the session as it was, so that the client's retry is accepted; a
  // stream's stays in its history, since the stream goes on with its next scan.
  absl::StatusOr<AcceptedScan> Take(ScanJob job);
  // Predict: a whole window of P consecutive scans of one sensor, without a session. OK: `done`
  // will be called; an error: it never is.
  absl::Status TakeWindow(const v1::PredictRequest& request, const grpc::ServerContextBase& context,
                          Clock::time_point accepted, std::function<bool()> cancelled,
                          PredictionCallback done);

  // Bytes of stream answers waiting to be written, over all streams: past
  // max_unwritten_bytes, stream scans are answered with RESOURCE_EXHAUSTED, not computed.
  void AddUnwrittenBytes(int64_t delta) { unwritten_bytes_.fetch_add(delta); }
  int64_t unwritten_bytes() const { return unwritten_bytes_.load(); }

 private:
  absl::StatusOr<DecodedScan> Decode(const v1::Scan& scan, const SessionSettings& settings);
  // A stream's session, opened with its first scan (taking its sensor over).
  absl::StatusOr<std::shared_ptr<SensorSession>> StreamSessionFor(
      const ScanJob& job, const SessionSettings& stream_settings);
  // The sensor's PredictNext session, opened with its first call.
  absl::StatusOr<std::shared_ptr<SensorSession>> UnarySessionFor(const ScanJob& job,
                                                                 SessionSettings settings);
  std::shared_ptr<SensorSession> NewSession(const std::string& sensor_id,
                                            const SessionSettings& settings) const;
  // Predict's window: each scan decoded, the scans one sensor's and consecutive; *last gets the
  // newest scan's meta.
  absl::StatusOr<PredictorInput> DecodeWindow(const v1::PredictRequest& request,
                                              const SessionSettings& settings, ScanMeta* last);
  // The session's first scan unlike its model's sensor is logged (once per session).
  void LogSensorMismatch(SensorSession& session, const DecodedScan& scan) const;
  void RecordAccepted(const AcceptedScan& accepted);
  // A stream's older window still queued (latest wins): withdrawn and answered with ABORTED.
  void WithdrawSuperseded(SensorSession& session, uint64_t sequence);
  // Queues a window; `done` gets the encoded prediction (or why there is none) exactly once
  // unless this returns an error. With a session, the window counts against its
  // max_queued_per_sensor until answered.
  absl::StatusOr<std::shared_ptr<WorkItem>> Submit(
      PredictorInput window, const SessionSettings& settings, ScanMeta meta,
      Clock::time_point accepted, Clock::time_point deadline, std::function<bool()> cancelled,
      PredictionCallback done, const std::shared_ptr<SensorSession>& session);

  const ServiceOptions& options_;
  const ModelRegistry* const models_;
  const Authoriser* const authoriser_;
  SessionStore* const sessions_;
  SessionLog* const session_log_;
  Batcher* const batcher_;
  HeapRelease* const heap_release_;
  ServerMetrics* const metrics_;
  std::atomic<int64_t> unwritten_bytes_{0};
};

// A gRPC deadline as a steady-clock time point (max when there is none).
Clock::time_point SteadyDeadline(std::chrono::system_clock::time_point deadline);

}  // namespace lidarcast::server
