# The proxy in Kubernetes: HAProxy discovering the replicas through the headless Service's DNS
# (server-template), routing each request by a consistent hash of x-sensor-id as in
# deploy/haproxy/haproxy.cfg. Clients connect to the lidarcast-proxy Service on :8080.
apiVersion: v1
kind: ConfigMap
metadata:
  name: lidarcast-haproxy
data:
  haproxy.cfg: |
    global
      log stdout format raw local0 info
    resolvers kube
      parse-resolv-conf
      hold valid 5s
    defaults
      mode http
      log global
      timeout connect 2s
      timeout client 1h
      timeout server 1h
      timeout tunnel 1h
      retries 2
      option redispatch 1
    frontend grpc
      bind :8080 proto h2
      default_backend lidarcast
    backend lidarcast
      balance hdr(x-sensor-id)
      hash-type consistent
      server-template r 12 lidarcast-headless:50051 proto h2 check inter 500ms resolvers kube init-addr none
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lidarcast-proxy
spec:
  replicas: 1
  selector:
    matchLabels: {app: lidarcast-proxy}
  template:
    metadata:
      labels: {app: lidarcast-proxy}
    spec:
      containers:
        - name: haproxy
          image: haproxy:2.6
          ports: [{name: grpc, containerPort: 8080}]
          volumeMounts: [{name: config, mountPath: /usr/local/etc/haproxy}]
      volumes:
        - name: config
          configMap: {name: lidarcast-haproxy}
---
apiVersion: v1
kind: Service
metadata:
  name: lidarcast-proxy
spec:
  selector: {app: lidarcast-proxy}
  ports: [{name: grpc, port: 8080, targetPort: grpc}]
