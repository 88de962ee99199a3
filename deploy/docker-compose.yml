# Three lidarcast-server replicas behind HAProxy (consistent hash on x-sensor-id), Prometheus
# scraping them and Grafana with the lidarcast dashboard provisioned. TLS with client
# certificates and bearer tokens are on; the files come from deploy/secrets/:
#   deploy/make-dev-secrets.sh            # once: a development CA, certificates, token, password
#   docker compose -f deploy/docker-compose.yml up --build
# gRPC through the proxy on :8080 (TLS, a client certificate and a token):
#   lidarcast-client --target localhost:8080 --tls_ca deploy/secrets/ca.crt \
#     --tls_cert deploy/secrets/client.crt --tls_key deploy/secrets/client.key \
#     --auth_token_file deploy/secrets/client.token --info
# Prometheus on 127.0.0.1:9090 (no authentication, so loopback only), Grafana on 127.0.0.1:3000
# (user admin, password in deploy/secrets/grafana-admin-password; no anonymous access).
# The replicas publish no port: their gRPC port is on the internal network "grpc" with the
# proxy, their plain-HTTP /metrics port on the internal network "metrics" with Prometheus.
x-hardening: &hardening
  read_only: true
  cap_drop: [ALL]
  security_opt: ["no-new-privileges:true"]
  tmpfs: ["/tmp:size=64m,mode=1777"]

x-server: &server
  <<: *hardening
  build: {context: .., dockerfile: Dockerfile}
  image: lidarcast:0.1.0
  user: "10001:10001"
  command:
    - --model=/opt/lidarcast/models/fusion-hdl64e-64x2048.lcm
    - --address=0.0.0.0:50051
    - --metrics_port=9464
    - --threads=2
    - --tls_cert=/run/secrets/server.crt
    - --tls_key=/run/secrets/server.key
    - --tls_client_ca=/run/secrets/ca.crt
    - --auth_tokens=/run/secrets/tokens
    - --max_concurrent_streams=100
    - --keepalive_time_ms=30000
    - --resource_quota_mb=512
    - --max_unwritten_mb=256
    - --max_unwritten_mb_per_stream=32
    - --write_stall_timeout_s=10
  environment:
    HOME: /tmp
  secrets:
    - {source: server_crt, target: server.crt}
    - {source: server_key, target: server.key}
    - {source: ca_crt, target: ca.crt}
    - {source: tokens, target: tokens}
  # The image's HEALTHCHECK checks the health service over mTLS with server.crt.
  expose: ["50051", "9464"]
  networks: [grpc, metrics]
  # As the Kubernetes Deployment: 2 cores; 400 MB idle, up to 1.2 GB overloaded, plus the
  # unwritten answers' 256 MB budget.
  cpus: 2
  mem_limit: 2g
  pids_limit: 512
  # Longer than the server's drain (--drain_grace_s, 10 s).
  stop_grace_period: 15s

services:
  server1: *server
  server2: *server
  server3: *server
  proxy:
    <<: *hardening
    image: haproxy:2.6.12
    user: "99:99"
    depends_on: [server1, server2, server3]
    environment:
      LIDARCAST_PROXY_BIND: 0.0.0.0:8080
      LIDARCAST_REPLICA_1: server1:50051
      LIDARCAST_REPLICA_2: server2:50051
      LIDARCAST_REPLICA_3: server3:50051
      LIDARCAST_PROXY_TLS_DIR: /run/secrets
    volumes: ["./haproxy/haproxy.cfg:/usr/local/etc/haproxy/haproxy.cfg:ro"]
    secrets:
      - {source: proxy_pem, target: proxy.pem}
      - {source: ca_crt, target: ca.crt}
    networks: [edge, grpc]
    # Published on every interface: the proxy serves only TLS clients with a certificate and
    # a token. Write "127.0.0.1:8080:8080" to keep it on this host.
    ports: ["8080:8080"]
    mem_limit: 512m
    pids_limit: 128
  prometheus:
    <<: *hardening
    image: prom/prometheus:v2.42.0
    # The image's nobody user, which owns /prometheus.
    user: "65534:65534"
    volumes:
      - ./prometheus/prometheus.yml:/etc/prometheus/prometheus.yml:ro
      - prometheus-data:/prometheus
    networks: [metrics, monitoring]
    ports: ["127.0.0.1:9090:9090"]
    mem_limit: 1g
    pids_limit: 256
  grafana:
    <<: *hardening
    image: grafana/grafana:9.5.0
    # The image's grafana user; its data directories belong to group 0.
    user: "472:0"
    depends_on: [prometheus]
    environment:
      GF_SECURITY_ADMIN_USER: admin
      GF_SECURITY_ADMIN_PASSWORD__FILE: /run/secrets/grafana-admin-password
      GF_AUTH_ANONYMOUS_ENABLED: "false"
      GF_USERS_ALLOW_SIGN_UP: "false"
      GF_USERS_ALLOW_ORG_CREATE: "false"
      GF_SECURITY_DISABLE_GRAVATAR: "true"
      GF_SECURITY_COOKIE_SAMESITE: strict
      GF_ANALYTICS_REPORTING_ENABLED: "false"
      GF_ANALYTICS_CHECK_FOR_UPDATES: "false"
      # The default also writes a log file, which the read-only root filesystem would refuse.
      GF_LOG_MODE: console
    secrets:
      - {source: grafana_admin_password, target: grafana-admin-password}
    volumes:
      - ./grafana/provisioning:/etc/grafana/provisioning:ro
      - ./grafana/dashboards:/var/lib/grafana/dashboards:ro
      - grafana-data:/var/lib/grafana
    networks: [monitoring]
    ports: ["127.0.0.1:3000:3000"]
    mem_limit: 512m
    pids_limit: 256

# Compose mounts these read-only at /run/secrets/<target>; a missing file is an error at start.
secrets:
  ca_crt: {file: ./secrets/ca.crt}
  server_crt: {file: ./secrets/server.crt}
  server_key: {file: ./secrets/server.key}
  proxy_pem: {file: ./secrets/proxy.pem}
  tokens: {file: ./secrets/tokens}
  grafana_admin_password: {file: ./secrets/grafana-admin-password}

networks:
  edge: {}
  grpc: {internal: true}
  metrics: {internal: true}
  monitoring: {}

volumes:
  prometheus-data: {}
  grafana-data: {}
