#include "lidarcast/server/authoriser.h"

#include "absl/strings/str_cat.h"

namespace lidarcast::server {

absl::StatusOr<std::string> Authoriser::Identify(const grpc::ServerContextBase& context,
                                                 const std::string& sensor_id) const {
  std::shared_ptr<const TokenTable> tokens;
  {
    absl::MutexLock lock(&mutex_);
    tokens = tokens_;
  }
  return AuthorizeCaller(context, *tokens, sensor_id);
}

void Authoriser::ReplaceTokens(TokenTable tokens) {
  auto table = std::make_shared<const TokenTable>(std::move(tokens));
  absl::MutexLock lock(&mutex_);
  tokens_ = std::move(table);
}

absl::Status Authoriser::CheckUnaryAccess(const SensorSession& session,
                                          const std::string& identity) {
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

}  // namespace lidarcast::server
