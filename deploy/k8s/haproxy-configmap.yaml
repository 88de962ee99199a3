# The proxy for Kubernetes: deploy/haproxy/haproxy.cfg as a ConfigMap, with the replicas given as
# the pods' stable names (use a StatefulSet named lidarcast with the headless Service for them):
#   kubectl create configmap lidarcast-haproxy --from-file=../haproxy/haproxy.cfg
# and run haproxy:2.6 with LIDARCAST_REPLICA_N=lidarcast-N.lidarcast-headless:50051.
apiVersion: v1
kind: ConfigMap
metadata:
  name: lidarcast-haproxy-env
data:
  LIDARCAST_PROXY_BIND: "0.0.0.0:8080"
  LIDARCAST_REPLICA_1: "lidarcast-0.lidarcast-headless:50051"
  LIDARCAST_REPLICA_2: "lidarcast-1.lidarcast-headless:50051"
  LIDARCAST_REPLICA_3: "lidarcast-2.lidarcast-headless:50051"
