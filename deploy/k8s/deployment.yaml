# lidarcast-server replicas; readiness and liveness through the gRPC health service
# (Kubernetes' built-in grpc probe, 1.24+). A pod that drains on SIGTERM reports NOT_SERVING and
# leaves the Service before in-flight work is cut (terminationGracePeriodSeconds > --drain_grace_s).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lidarcast
  labels: {app: lidarcast}
spec:
  replicas: 3
  selector:
    matchLabels: {app: lidarcast}
  template:
    metadata:
      labels: {app: lidarcast}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
    spec:
      terminationGracePeriodSeconds: 30
      securityContext: {runAsNonRoot: true, runAsUser: 10001}
      containers:
        - name: server
          image: lidarcast:latest
          args: ["--model", "/opt/lidarcast/models/tcnet-town-64x512.lcm",
                 "--address", "0.0.0.0:50051", "--metrics_port", "9464", "--drain_grace_s", "20"]
          ports:
            - {name: grpc, containerPort: 50051}
            - {name: metrics, containerPort: 9464}
          readinessProbe:
            grpc: {port: 50051}
            periodSeconds: 5
          livenessProbe:
            grpc: {port: 50051}
            initialDelaySeconds: 60
            periodSeconds: 10
          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {memory: 4Gi}
