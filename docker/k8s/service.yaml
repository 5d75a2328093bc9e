# Headless: the DNS name jointlimits.<namespace>.svc resolves to every ready
# replica's address, so gRPC clients balance calls and streams across replicas
# themselves (target dns:///jointlimits.<namespace>.svc.cluster.local:50051
# with the round_robin policy). A ClusterIP Service would balance TCP
# connections, and a client's one HTTP/2 connection would pin all its calls to
# one replica. See docker/README.md, "Deployment".
apiVersion: v1
kind: Service
metadata:
  name: jointlimits
  labels:
    app.kubernetes.io/name: jointlimits
    app.kubernetes.io/component: server
spec:
  clusterIP: None
  # Only ready replicas are in DNS (a starting or draining one is not).
  publishNotReadyAddresses: false
  selector:
    app.kubernetes.io/name: jointlimits
    app.kubernetes.io/component: server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: grpc
    # For monitoring/servicemonitor.yaml: each replica's /metrics.
    - name: metrics
      port: 9464
      targetPort: metrics
      protocol: TCP
      appProtocol: http
