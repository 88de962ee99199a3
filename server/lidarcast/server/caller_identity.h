// Who is calling: the bearer token of `--auth_tokens FILE` (each token names an identity and the
// sensor-id prefixes it may use) or, without tokens, the verified mTLS peer identity (the client
// certificate's SAN). Sessions belong to the identity that opened them.
#pragma once

#include <grpcpp/server_context.h>

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "lidarcast/rpc/call_metadata.h"

namespace lidarcast::server {

using v1::kSensorIdHeader;

struct AuthToken {
  std::string identity;                      // a name for logs; never the token itself
  std::string token;                         // the bearer token
  std::vector<std::string> sensor_prefixes;  // "*" allows every sensor
};

class TokenTable {
 public:
  // One token a line: `IDENTITY TOKEN PREFIX[,PREFIX...]`; blank lines and `#` comments skipped.
  static absl::StatusOr<TokenTable> Parse(absl::string_view text);

  // The entry of `token`, compared in constant time against every entry; null when unknown.
  const AuthToken* Find(absl::string_view token) const;
  bool empty() const { return tokens_.empty(); }

 private:
  std::vector<AuthToken> tokens_;
};

bool SensorAllowed(const AuthToken& token, absl::string_view sensor_id);

// The caller's identity for `sensor_id` ("" when there are no tokens and no mTLS peer):
// UNAUTHENTICATED without a known token when `tokens` has any, PERMISSION_DENIED for a sensor
// outside the token's prefixes or an `x-sensor-id` header naming another sensor. An empty
// `sensor_id` (calls about no sensor, such as GetModelInfo) checks only the token.
absl::StatusOr<std::string> AuthorizeCaller(const grpc::ServerContextBase& context,
                                            const TokenTable& tokens, absl::string_view sensor_id);

// A client-supplied string as it may appear in errors and logs: at most 200 bytes.
std::string BoundedEcho(absl::string_view text);

}  // namespace lidarcast::server
