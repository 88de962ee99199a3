#include "lidarcast/server/prediction_service.h"

#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/rpc/grpc_status.h"
#include "lidarcast/server/stream_session.h"

namespace lidarcast::server {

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
  absl::StatusOr<std::string> identity = state_->authoriser().Identify(*context, "");
  if (identity.ok()) state_->models().FillModelInfo(response);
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
  LIDARCAST_ASSIGN_OR_RETURN(std::string identity,
                             state_->authoriser().Identify(context, sensor_id));
  std::shared_ptr<SensorSession> session = state_->sessions().Find(sensor_id);
  if (session != nullptr) {
    LIDARCAST_RETURN_IF_ERROR(Authoriser::CheckUnaryAccess(*session, identity));
  }
  if (session == nullptr || state_->sessions().Remove(sensor_id, session.get()) == nullptr) {
    return absl::NotFoundError(absl::StrCat("there is no session for sensor '", sensor_id, "'"));
  }
  response->set_scans_accepted(session->scans_accepted());
  state_->session_log().Ended(sensor_id, "session_closed",
                              static_cast<int64_t>(session->scans_accepted()));
  return absl::OkStatus();
}

grpc::ServerUnaryReactor* PredictionService::PredictNext(grpc::CallbackServerContext* context,
                                                         const v1::PredictNextRequest* request,
                                                         v1::PredictNextResponse* response) {
  const Clock::time_point start = Clock::now();
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  ScanJob job;
  job.scan = &request->scan();
  job.options = &request->options();
  job.context = context;
  job.accepted = start;
  job.cancelled = [context] { return context->IsCancelled(); };
  job.done = [this, reactor, response, start](absl::StatusOr<v1::Prediction> p) {
    if (p.ok()) *response->mutable_prediction() = std::move(*p);
    Finish(reactor, "PredictNext", start, p.status());
  };
  absl::StatusOr<AcceptedScan> taken = state_->pipeline().Take(std::move(job));
  if (!taken.ok()) {
    Finish(reactor, "PredictNext", start, taken.status());
  } else if (taken->scans_needed > 0) {
    FillWarmingUp(request->scan().sequence(), *taken, response->mutable_warming_up());
    Finish(reactor, "PredictNext", start, absl::OkStatus());
  }
  return reactor;
}

grpc::ServerUnaryReactor* PredictionService::Predict(grpc::CallbackServerContext* context,
                                                     const v1::PredictRequest* request,
                                                     v1::PredictResponse* response) {
  const Clock::time_point start = Clock::now();
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  absl::Status taken = state_->pipeline().TakeWindow(
      *request, *context, start, [context] { return context->IsCancelled(); },
      [this, reactor, response, start](absl::StatusOr<v1::Prediction> p) {
        if (p.ok()) *response->mutable_prediction() = std::move(*p);
        Finish(reactor, "Predict", start, p.status());
      });
  if (!taken.ok()) Finish(reactor, "Predict", start, taken);
  return reactor;
}

}  // namespace lidarcast::server
