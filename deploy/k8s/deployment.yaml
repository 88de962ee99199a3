# lidarcast-server replicas, TLS with client certificates (mTLS) and bearer tokens on by default
# (docs/SECURITY.md, "Deployment"). Needs two Secrets in the namespace:
#   lidarcast-tls          tls.crt, tls.key, ca.crt: the server certificate (names "lidarcast",
#                          server and client auth), its key, and the CA that signs the clients'
#                          certificates (examples/cert-manager.yaml makes one)
#   lidarcast-auth-tokens  tokens: the --auth_tokens file (examples/secrets.example.yaml)
# Without them the pods do not start: there is no plaintext fallback. The server serves a renewed
# certificate within --tls_reload_interval_s of the Secret's update and re-reads the tokens on
# SIGHUP; anything else is a rolling restart (`kubectl rollout restart deployment/lidarcast`),
# which maxUnavailable 0 keeps from reducing capacity (the PodDisruptionBudget bounds node drains
# the same way).
#
# Kubernetes' grpc probes cannot speak TLS, so readiness runs lidarcast-client --health in the
# container (it presents the server's own certificate), and liveness is a TCP check. A pod that
# drains on SIGTERM reports NOT_SERVING and leaves the Service before in-flight work is cut
# (terminationGracePeriodSeconds > --drain_grace_s).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lidarcast
  labels: {app: lidarcast}
spec:
  replicas: 3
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
          image: lidarcast:0.1.0
          imagePullPolicy: IfNotPresent
          args:
            - --model=/opt/lidarcast/models/fusion-hdl64e-64x2048.lcm
            - --address=0.0.0.0:50051
            - --metrics_port=9464
            # 0 would mean every core of the node, far more than the CPU limit.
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
          # 400 MB idle and up to 1.2 GB overloaded for the shipped 64x512 model
          # (docs/PERFORMANCE.md, "Server memory"), plus the 256 MB of unwritten answers
          # --max_unwritten_mb allows. Requests = limits: the Guaranteed QoS class.
          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {cpu: "2", memory: 2Gi}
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
          emptyDir: {sizeLimit: 64Mi}
