// absl::Status <-> grpc::Status (the codes are the same numbers, google.rpc.Code), and the codes'
// names, for the server, the client library and their tools.
#pragma once

#include <grpcpp/support/status.h>

#include <string>

#include "absl/status/status.h"

namespace lidarcast::rpc {

grpc::Status ToGrpcStatus(const absl::Status& status);
absl::Status FromGrpcStatus(const grpc::Status& status);

// "OK", "INVALID_ARGUMENT", ... as gRPC names them (metric labels, reports).
std::string StatusCodeName(absl::StatusCode code);
// The same for a code as a number (an answer's error.code); unknown numbers are "UNKNOWN".
std::string StatusCodeName(int code);

}  // namespace lidarcast::rpc
