#include "lidarcast/server_startup/lifecycle.h"

#include <grpcpp/health_check_service_interface.h>

#include <chrono>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/file_util.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/server/structured_log.h"

namespace lidarcast::server {

sigset_t BlockServerSignals() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  return signals;
}

absl::StatusOr<TokenTable> ReadTokenFile(const std::string& path) {
  LIDARCAST_ASSIGN_OR_RETURN(std::string text, ReadFileBytes(path));
  return TokenTable::Parse(text);
}

void ReloadModelsAndTokens(const std::string& token_file, bool repository, ServiceState* state) {
  if (repository) {
    absl::StatusOr<std::string> changed = state->ReloadModels();
    LogEvent(changed.ok() ? LogLevel::kInfo : LogLevel::kError, "model_repository_scanned",
             {{"changes", changed.ok() ? *changed : changed.status().ToString()}});
  }
  if (token_file.empty()) return;
  absl::StatusOr<TokenTable> tokens = ReadTokenFile(token_file);
  if (tokens.ok() && tokens->empty()) {
    tokens = absl::InvalidArgumentError(token_file + " has no token (that would turn tokens off)");
  }
  if (!tokens.ok()) {
    LogEvent(LogLevel::kError, "tokens_not_reloaded", {{"error", tokens.status().ToString()}});
    return;
  }
  state->authoriser().ReplaceTokens(std::move(*tokens));
  LogEvent(LogLevel::kInfo, "tokens_reloaded", {{"file", token_file}});
}

void DrainServer(double grace_s, int signal_number, grpc::Server* server, ServiceState* state) {
  LogEvent(LogLevel::kInfo, "draining",
           {{"signal", signal_number == SIGTERM ? "SIGTERM" : "SIGINT"},
            {"grace_s", absl::StrCat(grace_s)}});
  server->GetHealthCheckService()->SetServingStatus(false);
  const auto grace = std::chrono::system_clock::now() +
                     std::chrono::milliseconds(static_cast<int64_t>(grace_s * 1000));
  server->Shutdown(grace);
  state->batcher().Stop();
  LogEvent(LogLevel::kInfo, "stopped", {});
}

}  // namespace lidarcast::server
