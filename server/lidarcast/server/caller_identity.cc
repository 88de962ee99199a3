#include "lidarcast/server/caller_identity.h"

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace lidarcast::server {
namespace {

constexpr size_t kMaxEcho = 200;

// Equal in time that depends only on the lengths.
bool ConstantTimeEqual(absl::string_view a, absl::string_view b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  const size_t n = std::max(a.size(), b.size());
  for (size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? a[i] : 0;
    const unsigned char y = i < b.size() ? b[i] : 0;
    diff |= x ^ y;
  }
  return diff == 0;
}

std::string Metadata(const grpc::ServerContextBase& context, absl::string_view key) {
  const auto& metadata = context.client_metadata();
  auto it = metadata.find(grpc::string_ref(key.data(), key.size()));
  if (it == metadata.end()) return "";
  return std::string(it->second.data(), it->second.size());
}

}  // namespace

std::string BoundedEcho(absl::string_view text) {
  if (text.size() <= kMaxEcho) return std::string(text);
  return absl::StrCat(text.substr(0, kMaxEcho), "... (", text.size(), " bytes)");
}

absl::StatusOr<TokenTable> TokenTable::Parse(absl::string_view text) {
  TokenTable table;
  int line_number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_number;
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> fields = absl::StrSplit(line, ' ', absl::SkipWhitespace());
    if (fields.size() != 3) {
      return absl::InvalidArgumentError(absl::StrCat(
          "auth tokens line ", line_number, ": expected IDENTITY TOKEN PREFIX[,PREFIX...]"));
    }
    if (fields[1].size() < 16) {
      return absl::InvalidArgumentError(
          absl::StrCat("auth tokens line ", line_number, ": a token needs 16 characters or more"));
    }
    for (const AuthToken& t : table.tokens_) {
      if (t.token == fields[1] || t.identity == fields[0]) {
        return absl::InvalidArgumentError(absl::StrCat("auth tokens line ", line_number,
                                                       ": the identity or token is listed twice"));
      }
    }
    AuthToken token{fields[0], fields[1], absl::StrSplit(fields[2], ',', absl::SkipEmpty())};
    table.tokens_.push_back(std::move(token));
  }
  if (table.tokens_.empty())
    return absl::InvalidArgumentError("the auth tokens file lists no token");
  return table;
}

const AuthToken* TokenTable::Find(absl::string_view token) const {
  const AuthToken* found = nullptr;
  for (const AuthToken& t : tokens_) {
    if (ConstantTimeEqual(t.token, token)) found = &t;
  }
  return found;
}

bool SensorAllowed(const AuthToken& token, absl::string_view sensor_id) {
  for (const std::string& prefix : token.sensor_prefixes) {
    if (prefix == "*" || absl::StartsWith(sensor_id, prefix)) return true;
  }
  return false;
}

absl::StatusOr<std::string> AuthorizeCaller(const grpc::ServerContextBase& context,
                                            const TokenTable& tokens, absl::string_view sensor_id) {
  const std::string header = Metadata(context, kSensorIdHeader);
  if (!header.empty() && header != sensor_id) {
    return absl::PermissionDeniedError(
        absl::StrCat("the ", kSensorIdHeader, " header names sensor '", BoundedEcho(header),
                     "', the scan sensor '", BoundedEcho(sensor_id), "'"));
  }
  if (!tokens.empty()) {
    const std::string authorization = Metadata(context, "authorization");
    absl::string_view bearer = authorization;
    if (!absl::ConsumePrefix(&bearer, "Bearer ")) {
      return absl::UnauthenticatedError(
          "this server needs an `authorization: Bearer TOKEN` header");
    }
    const AuthToken* token = tokens.Find(bearer);
    if (token == nullptr) return absl::UnauthenticatedError("the bearer token is not known");
    if (!sensor_id.empty() && !SensorAllowed(*token, sensor_id)) {
      return absl::PermissionDeniedError(absl::StrCat(
          "identity '", token->identity, "' may not use sensor '", BoundedEcho(sensor_id), "'"));
    }
    return absl::StrCat("token:", token->identity);
  }
  std::shared_ptr<const grpc::AuthContext> auth = context.auth_context();
  if (auth != nullptr && auth->IsPeerAuthenticated()) {
    std::vector<grpc::string_ref> peer = auth->GetPeerIdentity();
    if (!peer.empty()) return absl::StrCat("tls:", std::string(peer[0].data(), peer[0].size()));
  }
  return std::string();
}

}  // namespace lidarcast::server
