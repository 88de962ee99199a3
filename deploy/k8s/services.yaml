# A ClusterIP Service for the proxy and plain clients, and a headless Service whose DNS lists
# every pod, for clients that hash sensors onto replicas themselves.
apiVersion: v1
kind: Service
metadata:
  name: lidarcast
spec:
  selector: {app: lidarcast}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc}
    - {name: metrics, port: 9464, targetPort: metrics}
---
apiVersion: v1
kind: Service
metadata:
  name: lidarcast-headless
spec:
  clusterIP: None
  selector: {app: lidarcast}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc}
