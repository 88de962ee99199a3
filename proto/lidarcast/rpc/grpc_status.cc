#include "lidarcast/rpc/grpc_status.h"

#include "absl/strings/ascii.h"

namespace lidarcast::rpc {

grpc::Status ToGrpcStatus(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()), std::string(status.message()));
}

absl::Status FromGrpcStatus(const grpc::Status& status) {
  if (status.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()), status.error_message());
}

std::string StatusCodeName(absl::StatusCode code) {
  // absl's names are "INVALID_ARGUMENT" style already, except for OK.
  return code == absl::StatusCode::kOk ? "OK"
                                       : absl::AsciiStrToUpper(absl::StatusCodeToString(code));
}

std::string StatusCodeName(int code) {
  constexpr int kHighestCode = static_cast<int>(absl::StatusCode::kUnauthenticated);
  if (code < 0 || code > kHighestCode) return "UNKNOWN";
  return StatusCodeName(static_cast<absl::StatusCode>(code));
}

}  // namespace lidarcast::rpc
