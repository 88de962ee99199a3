# The GPU variant: an image built with a CUDA-enabled LibTorch (Dockerfile BASE_IMAGE), one GPU
# per pod, the engine on cuda. Apply instead of deployment.yaml.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lidarcast
  labels: {app: lidarcast}
spec:
  replicas: 2
  selector:
    matchLabels: {app: lidarcast}
  template:
    metadata:
      labels: {app: lidarcast}
    spec:
      terminationGracePeriodSeconds: 30
      securityContext: {runAsNonRoot: true, runAsUser: 10001}
      containers:
        - name: server
          image: lidarcast:cuda
          args: ["--model", "/opt/lidarcast/models/tcnet-town-64x512.lcm", "--device", "cuda",
                 "--max_batch_size", "16", "--max_queue_delay_us", "2000",
                 "--address", "0.0.0.0:50051", "--metrics_port", "9464", "--drain_grace_s", "20"]
          ports:
            - {name: grpc, containerPort: 50051}
            - {name: metrics, containerPort: 9464}
          readinessProbe: {grpc: {port: 50051}, periodSeconds: 5}
          livenessProbe: {grpc: {port: 50051}, initialDelaySeconds: 60, periodSeconds: 10}
          resources:
            limits: {nvidia.com/gpu: 1, memory: 8Gi}
