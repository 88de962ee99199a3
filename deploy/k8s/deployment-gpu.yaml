# The GPU variant: an image built with a CUDA-enabled LibTorch (Dockerfile BASE_IMAGE, tagged
# 0.1.0-cuda), one GPU per pod, the engine on cuda. Apply instead of deployment.yaml; everything
# else (Secrets, TLS, tokens, probes, hardening, NetworkPolicy) is the same as there.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lidarcast
  labels: {app: lidarcast}
spec:
  replicas: 2
  strategy:
    type: RollingUpdate
    rollingUpdate: {maxUnavailable: 0, maxSurge: 1}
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
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: server
          image: lidarcast:0.1.0-cuda
          imagePullPolicy: IfNotPresent
          args:
            - --model=/opt/lidarcast/models/fusion-hdl64e-64x2048.lcm
            # CUDA defaults: 2 engines (streams), batches up to 32, 1 ms batching delay.
            - --device=cuda:0
            - --address=0.0.0.0:50051
            - --metrics_port=9464
            - --threads=2
            - --drain_grace_s=20
            - --tls_cert=/etc/lidarcast/tls/tls.crt
            - --tls_key=/etc/lidarcast/tls/tls.key
            - --tls_client_ca=/etc/lidarcast/tls/ca.crt
            - --auth_tokens=/etc/lidarcast/auth/tokens
            - --max_concurrent_streams=100
            - --keepalive_time_ms=30000
            - --resource_quota_mb=512
            - --max_unwritten_mb=256
            - --max_unwritten_mb_per_stream=32
            - --write_stall_timeout_s=10
          env:
            - {name: HOME, value: /tmp}
            # The CUDA JIT cache must be writable; the root filesystem is not.
            - {name: CUDA_CACHE_PATH, value: /tmp/cuda-cache}
          ports:
            - {name: grpc, containerPort: 50051}
            - {name: metrics, containerPort: 9464}
          startupProbe:
            exec:
              command: &health [lidarcast-client, --target=127.0.0.1:50051, --health,
                                --deadline_ms=2000, --tls_server_name=lidarcast,
                                --tls_ca=/etc/lidarcast/tls/ca.crt,
                                --tls_cert=/etc/lidarcast/tls/tls.crt,
                                --tls_key=/etc/lidarcast/tls/tls.key]
            periodSeconds: 5
            timeoutSeconds: 4
            failureThreshold: 36
          readinessProbe:
            exec: {command: *health}
            periodSeconds: 5
            timeoutSeconds: 4
          livenessProbe:
            tcpSocket: {port: grpc}
            periodSeconds: 10
            failureThreshold: 3
          # Host memory: the CUDA context and LibTorch's CUDA libraries come on top of the CPU
          # figures; not measured here (no GPU lent), so the earlier 8 GiB bound stays.
          resources:
            requests: {cpu: "2", memory: 4Gi}
            limits: {cpu: "2", memory: 8Gi, nvidia.com/gpu: 1}
          securityContext:
            runAsNonRoot: true
            runAsUser: 10001
            runAsGroup: 10001
            readOnlyRootFilesystem: true
            allowPrivilegeEscalation: false
            privileged: false
            capabilities: {drop: [ALL]}
            seccompProfile: {type: RuntimeDefault}
          volumeMounts:
            - {name: tls, mountPath: /etc/lidarcast/tls, readOnly: true}
            - {name: auth, mountPath: /etc/lidarcast/auth, readOnly: true}
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: tls
          secret: {secretName: lidarcast-tls, defaultMode: 0440}
        - name: auth
          secret: {secretName: lidarcast-auth-tokens, defaultMode: 0440}
        - name: tmp
          emptyDir: {sizeLimit: 1Gi}
