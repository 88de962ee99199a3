#include "grpc_status.h"

#include "absl/strings/ascii.h"

namespace lidarcast::server {

std::string StatusCodeName(absl::StatusCode code) {
  // absl's names are "INVALID_ARGUMENT" style already, except for OK.
  return code == absl::StatusCode::kOk ? "OK"
                                       : absl::AsciiStrToUpper(absl::StatusCodeToString(code));
}

}  // namespace lidarcast::server
