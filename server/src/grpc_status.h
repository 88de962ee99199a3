// absl::Status to grpc::Status (the codes are the same numbers, google.rpc.Code).
#pragma once

#include <grpcpp/support/status.h>

#include <string>

#include "absl/status/status.h"

namespace lidarcast::server {

inline grpc::Status ToGrpcStatus(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()), std::string(status.message()));
}

// "OK", "INVALID_ARGUMENT", ... for metric labels.
std::string StatusCodeName(absl::StatusCode code);

}  // namespace lidarcast::server
