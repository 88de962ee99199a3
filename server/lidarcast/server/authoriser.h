// Who may do what: the caller's identity for a sensor (caller_identity.h, against the token table
// in force) and whether that identity may feed or close a sensor's session.
#pragma once

#include <grpcpp/server_context.h>

#include <memory>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "lidarcast/server/caller_identity.h"
#include "lidarcast/server/sensor_session.h"

namespace lidarcast::server {

class Authoriser {
 public:
  explicit Authoriser(TokenTable tokens)
      : tokens_(std::make_shared<const TokenTable>(std::move(tokens))) {}

  // The caller's identity for the sensor (see AuthorizeCaller); "" names no sensor.
  absl::StatusOr<std::string> Identify(const grpc::ServerContextBase& context,
                                       const std::string& sensor_id) const
      ABSL_LOCKS_EXCLUDED(mutex_);
  // A new token table for calls from now on (SIGHUP); sessions keep their owners.
  void ReplaceTokens(TokenTable tokens) ABSL_LOCKS_EXCLUDED(mutex_);

  // Whether `identity` may feed or close `session` through the unary calls: FAILED_PRECONDITION
  // for a stream's session, PERMISSION_DENIED for another caller's.
  static absl::Status CheckUnaryAccess(const SensorSession& session, const std::string& identity);

 private:
  mutable absl::Mutex mutex_;
  std::shared_ptr<const TokenTable> tokens_ ABSL_GUARDED_BY(mutex_);
};

}  // namespace lidarcast::server
