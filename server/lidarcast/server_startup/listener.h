// Where lidarcast-server listens: gRPC on its address with the connection limits (TLS when
// certificate files are given) and the Prometheus /metrics endpoint.
#pragma once

#include <grpcpp/grpcpp.h>
#include <grpcpp/resource_quota.h>
#include <prometheus/exposer.h>

#include <memory>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "lidarcast/server/server_metrics.h"

namespace lidarcast::server {

struct ListenerOptions {
  std::string address = "0.0.0.0:50051";
  int max_message_bytes = 32 << 20;
  int max_concurrent_streams = 100;  // 0: gRPC's default
  int keepalive_time_ms = 30000;     // 0: no server pings
  int keepalive_timeout_ms = 10000;
  int max_connection_age_s = 0;  // 0: connections live on
  int resource_quota_mb = 0;     // 0: no quota
  double drain_grace_s = 10;     // also the grace of an aged connection
};

// PEM files for TLS; none: plaintext. With a client CA, clients must present a certificate it
// signed.
struct TlsFiles {
  std::string cert, key, client_ca;
  int reload_interval_s = 60;
};

// gRPC's file-watching provider: a certificate, key or CA replaced on disk is served within
// reload_interval_s, without a restart (rotation). INVALID_ARGUMENT for a certificate without
// its key; the error of a file that cannot be read.
absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> ServerCredentialsFor(const TlsFiles& tls);

// The gRPC server (health checking and reflection on) serving `service`; `quota` holds the
// resource quota and must outlive the server; *bound_port: the port it listens on (address
// ":0" picks one). UNAVAILABLE when it cannot listen.
absl::StatusOr<std::unique_ptr<grpc::Server>> StartGrpcServer(
    const ListenerOptions& options, const std::shared_ptr<grpc::ServerCredentials>& credentials,
    grpc::Service* service, std::optional<grpc::ResourceQuota>* quota, int* bound_port);

// /metrics on address:port, or none (null) with port 0; UNAVAILABLE when it cannot listen.
absl::StatusOr<std::unique_ptr<prometheus::Exposer>> StartMetricsEndpoint(
    const std::string& address, int port, ServerMetrics* metrics);

}  // namespace lidarcast::server
