#include "lidarcast/server_startup/listener.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/security/server_credentials.h>
#include <grpcpp/security/tls_certificate_provider.h>
#include <grpcpp/security/tls_credentials_options.h>

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/file_util.h"

namespace lidarcast::server {

absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> ServerCredentialsFor(const TlsFiles& tls) {
  if (tls.cert.empty() && tls.key.empty() && tls.client_ca.empty()) {
    return grpc::InsecureServerCredentials();
  }
  if (tls.cert.empty() || tls.key.empty()) {
    return absl::InvalidArgumentError("TLS needs both --tls_cert and --tls_key");
  }
  for (const std::string& path : {tls.cert, tls.key, tls.client_ca}) {
    if (path.empty()) continue;
    if (absl::StatusOr<std::string> pem = ReadFileBytes(path); !pem.ok()) return pem.status();
  }
  const int interval = std::max(1, tls.reload_interval_s);
  auto provider = std::make_shared<grpc::experimental::FileWatcherCertificateProvider>(
      tls.key, tls.cert, tls.client_ca, static_cast<unsigned int>(interval));
  grpc::experimental::TlsServerCredentialsOptions options(provider);
  options.watch_identity_key_cert_pairs();
  if (!tls.client_ca.empty()) {
    options.watch_root_certs();
    options.set_cert_request_type(GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
  } else {
    options.set_cert_request_type(GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
  }
  return grpc::experimental::TlsServerCredentials(options);
}

absl::StatusOr<std::unique_ptr<grpc::Server>> StartGrpcServer(
    const ListenerOptions& options, const std::shared_ptr<grpc::ServerCredentials>& credentials,
    grpc::Service* service, std::optional<grpc::ResourceQuota>* quota, int* bound_port) {
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(options.address, credentials, bound_port);
  builder.SetMaxReceiveMessageSize(options.max_message_bytes);
  builder.SetMaxSendMessageSize(options.max_message_bytes);
  if (const int n = options.max_concurrent_streams; n > 0) {
    builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS, n);
  }
  if (const int ms = options.keepalive_time_ms; ms > 0) {
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, ms);
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS,
                               std::max(1, options.keepalive_timeout_ms));
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  }
  // Clients' keepalive pings (the client library's: 30 s) are welcome down to 10 s apart; by
  // default gRPC counts pings more often than every 5 minutes without data as abuse.
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10000);
  if (const int s = options.max_connection_age_s; s > 0) {
    builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_MS, s * 1000);
    builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_GRACE_MS,
                               static_cast<int>(options.drain_grace_s * 1000));
  }
  if (const int mb = options.resource_quota_mb; mb > 0) {
    quota->emplace("lidarcast-server");
    (*quota)->Resize(static_cast<size_t>(mb) << 20);
    builder.SetResourceQuota(**quota);
  }
  builder.RegisterService(service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || *bound_port == 0) {
    return absl::UnavailableError(absl::StrCat("cannot listen on ", options.address));
  }
  return server;
}

absl::StatusOr<std::unique_ptr<prometheus::Exposer>> StartMetricsEndpoint(
    const std::string& address, int port, ServerMetrics* metrics) {
  std::unique_ptr<prometheus::Exposer> exposer;
  if (port > 0) {
    try {
      exposer = std::make_unique<prometheus::Exposer>(absl::StrCat(address, ":", port));
    } catch (const std::exception& e) {
      return absl::UnavailableError(absl::StrCat("metrics port ", port, ": ", e.what()));
    }
    exposer->RegisterCollectable(metrics->registry());
  }
  return exposer;
}

}  // namespace lidarcast::server
