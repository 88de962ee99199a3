// lidarcast-server's life after start: the signals it waits for, what SIGHUP reloads, and the
// drain on SIGTERM or SIGINT.
#pragma once

#include <grpcpp/grpcpp.h>
#include <signal.h>

#include <string>

#include "absl/status/statusor.h"
#include "lidarcast/server/caller_identity.h"
#include "lidarcast/server/service_state.h"

namespace lidarcast::server {

// SIGTERM, SIGINT and SIGHUP, blocked on the calling thread so that sigwait takes them; every
// thread started later inherits the mask.
sigset_t BlockServerSignals();

absl::StatusOr<TokenTable> ReadTokenFile(const std::string& path);

// SIGHUP: scans the model repository (with one) and re-reads token_file (when not empty). A
// token file that cannot be read, does not parse or holds no token (that would turn tokens
// off) is refused and the tokens in use stay. Each outcome is logged.
void ReloadModelsAndTokens(const std::string& token_file, bool repository, ServiceState* state);

// Refuses new calls, lets in-flight ones finish within grace_s, then cancels them and stops
// the batcher.
void DrainServer(double grace_s, int signal_number, grpc::Server* server, ServiceState* state);

}  // namespace lidarcast::server
