// The lidarcast.v1.LidarCast service on gRPC's callback API: the unary calls here, the stream
// in stream_session.h. Requests never block a gRPC thread on the network: windows go to the
// batcher and the calls finish from its threads.
#pragma once

#include "lidarcast/server/service_state.h"
#include "lidarcast/v1/lidarcast.grpc.pb.h"

namespace lidarcast::server {

class PredictionService final : public v1::LidarCast::CallbackService {
 public:
  explicit PredictionService(ServiceState* state) : state_(state) {}

  grpc::ServerBidiReactor<v1::StreamPredictRequest, v1::StreamPredictResponse>* StreamPredict(
      grpc::CallbackServerContext* context) override;
  grpc::ServerUnaryReactor* PredictNext(grpc::CallbackServerContext* context,
                                        const v1::PredictNextRequest* request,
                                        v1::PredictNextResponse* response) override;
  grpc::ServerUnaryReactor* Predict(grpc::CallbackServerContext* context,
                                    const v1::PredictRequest* request,
                                    v1::PredictResponse* response) override;
  grpc::ServerUnaryReactor* GetModelInfo(grpc::CallbackServerContext* context,
                                         const v1::GetModelInfoRequest* request,
                                         v1::ModelInfo* response) override;
  grpc::ServerUnaryReactor* CloseSession(grpc::CallbackServerContext* context,
                                         const v1::CloseSessionRequest* request,
                                         v1::CloseSessionResponse* response) override;

 private:
  // Finishes a unary call and records it.
  void Finish(grpc::ServerUnaryReactor* reactor, const char* rpc, Clock::time_point start,
              const absl::Status& status);
  absl::Status CloseSessionOf(const grpc::CallbackServerContext& context,
                              const std::string& sensor_id, v1::CloseSessionResponse* response);

  ServiceState* state_;
};

}  // namespace lidarcast::server
