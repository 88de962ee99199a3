# Three lidarcast-server replicas behind HAProxy (consistent hash on x-sensor-id), Prometheus
# scraping them and Grafana with the lidarcast dashboard provisioned.
#   docker compose -f deploy/docker-compose.yml up --build
# gRPC through the proxy on :8080, Prometheus on :9090, Grafana on :3000 (admin/admin).
services:
  server1: &server
    build: {context: .., dockerfile: Dockerfile}
    image: lidarcast:latest
    expose: ["50051", "9464"]
  server2: *server
  server3: *server
  proxy:
    image: haproxy:2.6
    depends_on: [server1, server2, server3]
    environment:
      LIDARCAST_PROXY_BIND: 0.0.0.0:8080
      LIDARCAST_REPLICA_1: server1:50051
      LIDARCAST_REPLICA_2: server2:50051
      LIDARCAST_REPLICA_3: server3:50051
    volumes: ["./haproxy/haproxy.cfg:/usr/local/etc/haproxy/haproxy.cfg:ro"]
    ports: ["8080:8080"]
  prometheus:
    image: prom/prometheus:v2.42.0
    volumes: ["./prometheus/prometheus.yml:/etc/prometheus/prometheus.yml:ro"]
    ports: ["9090:9090"]
  grafana:
    image: grafana/grafana:9.5.0
    depends_on: [prometheus]
    volumes:
      - ./grafana/provisioning:/etc/grafana/provisioning:ro
      - ./grafana/dashboards:/var/lib/grafana/dashboards:ro
    ports: ["3000:3000"]
