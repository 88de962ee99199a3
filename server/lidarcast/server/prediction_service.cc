#include "lidarcast/server/prediction_service.h"

#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/rpc/grpc_status.h"
#include "lidarcast/server/scan_gap.h"
#include "lidarcast/server/stream_session.h"
#include "lidarcast/server/structured_log.h"

namespace lidarcast::server {
namespace {

ScanMeta MetaOf(const v1::Scan& scan) {
  ScanMeta meta;
  meta.sensor_id = scan.sensor_id();
  meta.sequence = scan.sequence();
  meta.timestamp_us = scan.timestamp_us();
  return meta;
}

// Whether `identity` may feed or close `session` through the unary calls.
absl::Status CheckUnaryAccess(const SensorSession& session, const std::string& identity) {
  if (session.settings().stream_owned) {
    return absl::FailedPreconditionError(
        absl::StrCat("sensor '", session.sensor_id(),
                     "' is served by an open StreamPredict stream; only that stream may feed or "
                     "end its session"));
  }
  if (session.settings().owner != identity) {
    return absl::PermissionDeniedError(absl::StrCat("the session of sensor '", session.sensor_id(),
                                                    "' belongs to another caller"));
  }
  return absl::OkStatus();
}

// A window the queue refused, or that waited past its deadline, leaves the session as it was
// before its scan, so that the client's retry of the same scan is accepted.
bool Retryable(const absl::Status& status) {
  return absl::IsResourceExhausted(status) || absl::IsDeadlineExceeded(status) ||
         absl::IsUnavailable(status);
}

}  // namespace

void PredictionService::Finish(grpc::ServerUnaryReactor* reactor, const char* rpc,
                               Clock::time_point start, const absl::Status& status) {
  state_->metrics().RecordRequest(rpc, rpc::StatusCodeName(status.code()),
                                  std::chrono::duration<double>(Clock::now() - start).count());
  reactor->Finish(rpc::ToGrpcStatus(status));
}

grpc::ServerBidiReactor<v1::StreamPredictRequest, v1::StreamPredictResponse>*
PredictionService::StreamPredict(grpc::CallbackServerContext* context) {
  return new StreamSession(state_, context);
}

grpc::ServerUnaryReactor* PredictionService::GetModelInfo(grpc::CallbackServerContext* context,
                                                          const v1::GetModelInfoRequest*,
                                                          v1::ModelInfo* response) {
  const Clock::time_point start = Clock::now();
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  absl::StatusOr<std::string> identity = state_->Authorize(*context, "");
  if (identity.ok()) state_->FillModelInfo(response);
  Finish(reactor, "GetModelInfo", start, identity.status());
  return reactor;
}

grpc::ServerUnaryReactor* PredictionService::CloseSession(grpc::CallbackServerContext* context,
                                                          const v1::CloseSessionRequest* request,
                                                          v1::CloseSessionResponse* response) {
  const Clock::time_point start = Clock::now();
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  Finish(reactor, "CloseSession", start, CloseSessionOf(*context, request->sensor_id(), response));
  return reactor;
}

absl::Status PredictionService::CloseSessionOf(const grpc::CallbackServerContext& context,
                                               const std::string& sensor_id,
                                               v1::CloseSessionResponse* response) {
  LIDARCAST_RETURN_IF_ERROR(ValidateSensorId(sensor_id));
  LIDARCAST_ASSIGN_OR_RETURN(std::string identity, state_->Authorize(context, sensor_id));
  std::shared_ptr<SensorSession> session = state_->sessions().Find(sensor_id);
  if (session != nullptr) {
    LIDARCAST_RETURN_IF_ERROR(CheckUnaryAccess(*session, identity));
  }
  if (session == nullptr || state_->sessions().Remove(sensor_id, session.get()) == nullptr) {
    return absl::NotFoundError(absl::StrCat("there is no session for sensor '", sensor_id, "'"));
  }
  response->set_scans_accepted(session->scans_accepted());
  state_->SessionEnded(sensor_id, "session_closed",
                       static_cast<int64_t>(session->scans_accepted()));
  return absl::OkStatus();
}

grpc::ServerUnaryReactor* PredictionService::PredictNext(grpc::CallbackServerContext* context,
                                                         const v1::PredictNextRequest* request,
                                                         v1::PredictNextResponse* response) {
  const Clock::time_point start = Clock::now();
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  absl::Status status = StartPredictNext(context, request, response, reactor, start);
  if (!status.ok()) Finish(reactor, "PredictNext", start, status);
  return reactor;
}

// Returns OK when the call finishes later (from the batcher) or has already finished.
absl::Status PredictionService::StartPredictNext(grpc::CallbackServerContext* context,
                                                 const v1::PredictNextRequest* request,
                                                 v1::PredictNextResponse* response,
                                                 grpc::ServerUnaryReactor* reactor,
                                                 Clock::time_point start) {
  LIDARCAST_ASSIGN_OR_RETURN(SessionSettings settings, state_->ResolveSettings(request->options()));
  LIDARCAST_ASSIGN_OR_RETURN(DecodedScan scan, state_->Decode(request->scan(), settings));
  const std::string& id = request->scan().sensor_id();
  LIDARCAST_ASSIGN_OR_RETURN(std::string identity, state_->Authorize(*context, id));
  settings.owner = identity;
  bool created = false;
  LIDARCAST_ASSIGN_OR_RETURN(std::shared_ptr<SensorSession> session,
                             state_->sessions().GetOrCreate(id, [&] {
                               created = true;
                               return state_->NewSession(id, settings);
                             }));
  LIDARCAST_RETURN_IF_ERROR(CheckUnaryAccess(*session, identity));
  if (session->settings().model_index != settings.model_index) {
    return absl::FailedPreconditionError(
        absl::StrCat("sensor '", BoundedEcho(id), "' has a session for the model '",
                     state_->model(session->settings().model_index).name,
                     "'; close it (CloseSession) before sending scans for another model"));
  }
  if (created) state_->SessionOpened(*session, "PredictNext");
  state_->LogSensorMismatch(*session, scan);
  PredictorInput window;
  LIDARCAST_ASSIGN_OR_RETURN(
      AcceptedScan accepted,
      session->Accept(request->scan().sequence(), request->scan().timestamp_us(), scan.ranges,
                      scan.pose, &window));
  state_->RecordAccepted(accepted);
  if (accepted.scans_needed > 0) {
    FillWarmingUp(request->scan().sequence(), accepted, response->mutable_warming_up());
    Finish(reactor, "PredictNext", start, absl::OkStatus());
    return absl::OkStatus();
  }
  const uint64_t sequence = request->scan().sequence();
  ScanMeta meta = MetaOf(request->scan());
  meta.filled_inputs = accepted.filled_inputs;
  meta.sensor_mismatch = std::move(scan.mismatches);
  absl::StatusOr<std::shared_ptr<WorkItem>> item = state_->SubmitWindow(
      std::move(window), session->settings(), std::move(meta), start,
      SteadyDeadline(context->deadline()), [context] { return context->IsCancelled(); },
      [this, reactor, response, start, session, sequence](absl::StatusOr<v1::Prediction> p) {
        if (p.ok()) {
          *response->mutable_prediction() = std::move(*p);
        } else if (Retryable(p.status())) {
          session->Revert(sequence);
        }
        Finish(reactor, "PredictNext", start, p.status());
      },
      session);
  if (!item.ok() && Retryable(item.status())) session->Revert(sequence);
  return item.status();
}

absl::StatusOr<PredictorInput> PredictionService::DecodeWindow(const v1::PredictRequest& request,
                                                               const SessionSettings& settings,
                                                               ScanMeta* last) {
  const int past = state_->model(settings.model_index).past_frames();
  if (request.scans_size() != past) {
    return absl::InvalidArgumentError(absl::StrCat("Predict takes a window of exactly ", past,
                                                   " scans, not ", request.scans_size()));
  }
  PredictorInput window;
  std::vector<SensorMismatch> mismatches;  // the newest scan's, answered with the window
  for (int i = 0; i < past; ++i) {
    const v1::Scan& scan = request.scans(i);
    if (i > 0 && scan.sensor_id() != request.scans(0).sensor_id()) {
      return absl::InvalidArgumentError("all scans of a window must come from one sensor");
    }
    if (i > 0 && scan.sequence() <= request.scans(i - 1).sequence()) {
      return absl::InvalidArgumentError(
          absl::StrCat("scan ", i,
                       " of the window does not have a higher sequence number than "
                       "the scan before it"));
    }
    if (i > 0) {
      const v1::Scan& before = request.scans(i - 1);
      const ScanGap gap = FindGap(before.sequence(), before.timestamp_us(), scan.sequence(),
                                  scan.timestamp_us(), settings.period_us, settings.gap_tolerance);
      if (gap.found) {
        return absl::InvalidArgumentError(
            absl::StrCat("the window's scans must be consecutive, one period (", settings.period_us,
                         " us) apart: ", gap.why));
      }
    }
    absl::StatusOr<DecodedScan> decoded = state_->Decode(scan, settings);
    if (!decoded.ok()) {
      return absl::Status(decoded.status().code(),
                          absl::StrCat("scan ", i, ": ", decoded.status().message()));
    }
    window.past_ranges.push_back(std::move(decoded->ranges));
    if (decoded->pose) window.past_poses.push_back(*decoded->pose);
    if (i == past - 1) mismatches = std::move(decoded->mismatches);
  }
  if (static_cast<int>(window.past_poses.size()) != past) window.past_poses.clear();
  *last = MetaOf(request.scans(past - 1));
  last->sensor_mismatch = std::move(mismatches);
  return window;
}

grpc::ServerUnaryReactor* PredictionService::Predict(grpc::CallbackServerContext* context,
                                                     const v1::PredictRequest* request,
                                                     v1::PredictResponse* response) {
  const Clock::time_point start = Clock::now();
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  absl::StatusOr<SessionSettings> settings = state_->ResolveSettings(request->options());
  ScanMeta meta;
  absl::StatusOr<PredictorInput> window =
      settings.ok() ? DecodeWindow(*request, *settings, &meta) : settings.status();
  if (window.ok()) {
    absl::StatusOr<std::string> identity = state_->Authorize(*context, meta.sensor_id);
    if (!identity.ok()) window = identity.status();
  }
  if (!window.ok()) {
    Finish(reactor, "Predict", start, window.status());
    return reactor;
  }
  absl::StatusOr<std::shared_ptr<WorkItem>> item = state_->SubmitWindow(
      std::move(*window), *settings, meta, start, SteadyDeadline(context->deadline()),
      [context] { return context->IsCancelled(); },
      [this, reactor, response, start](absl::StatusOr<v1::Prediction> p) {
        if (p.ok()) *response->mutable_prediction() = std::move(*p);
        Finish(reactor, "Predict", start, p.status());
      });
  if (!item.ok()) Finish(reactor, "Predict", start, item.status());
  return reactor;
}

}  // namespace lidarcast::server
