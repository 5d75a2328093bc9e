# jointlimits-server replicas serving the limit sets of the ConfigMap
# `jointlimits-limit-sets` (configmap.yaml), mounted read-only: every replica
# serves the same sets, and reloads them when the ConfigMap changes (the
# kubelet swaps the mounted files atomically; the server reports the new
# versions). Writes (Put/Delete) are refused with FAILED_PRECONDITION: limit
# sets are changed by changing the ConfigMap (kubectl apply), not over gRPC.
#
# The image is docker/Dockerfile's (`make image`), pushed to your registry:
# replace `jointlimits:latest` below (or `kubectl set image`).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: jointlimits
  labels:
    app.kubernetes.io/name: jointlimits
    app.kubernetes.io/component: server
spec:
  replicas: 3
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: jointlimits
      app.kubernetes.io/component: server
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: jointlimits
        app.kubernetes.io/component: server
      # For a Prometheus that discovers pods by annotation (the usual
      # kubernetes-pods scrape job); with the Prometheus Operator, use
      # monitoring/servicemonitor.yaml instead.
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      # preStop (5 s) + the server's drain (--shutdown-timeout-s, 5 s) fit.
      terminationGracePeriodSeconds: 30
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      # One replica per node where the cluster allows it.
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: jointlimits
              app.kubernetes.io/component: server
      containers:
        - name: server
          image: jointlimits:latest
          imagePullPolicy: IfNotPresent
          # The image's defaults (JOINTLIMITS_LISTEN=0.0.0.0:50051, ...) hold;
          # the read-only mode serves the mounted ConfigMap instead of a store.
          args:
            - --read-only-dir
            - /etc/jointlimits/limit-sets
          env:
            # In-cluster plaintext (as the image's default): kubelet gRPC
            # probes cannot speak TLS. Who may connect: a NetworkPolicy, or a
            # mesh's mTLS.
            - name: JOINTLIMITS_PLAINTEXT
              value: "true"
            # Clients move to a new connection every 5 minutes, re-resolving
            # the headless Service, so new replicas get their share soon
            # after a scale-up (calls in progress are not cut).
            - name: JOINTLIMITS_MAX_CONNECTION_AGE_S
              value: "300"
            # How often the mounted limit sets are checked for changes.
            - name: JOINTLIMITS_RELOAD_INTERVAL_S
              value: "2"
            - name: JOINTLIMITS_LOG_LEVEL
              value: info
            - name: JOINTLIMITS_MAX_MESSAGE_MB
              value: "64"
            # Prometheus metrics (plaintext HTTP, GET /metrics) on the pod's
            # address, as the image's default; per-joint series stay off.
            - name: JOINTLIMITS_METRICS_LISTEN
              value: 0.0.0.0:9464
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: metrics
              containerPort: 9464
              protocol: TCP
          # Native gRPC probes (grpc.health.v1, the whole server: service "").
          # The server is NOT_SERVING while it starts and while it drains, so
          # a draining replica leaves the Service's DNS answers first.
          startupProbe:
            grpc:
              port: 50051
            periodSeconds: 2
            failureThreshold: 30
          readinessProbe:
            grpc:
              port: 50051
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50051
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          lifecycle:
            # Give endpoints and client-side resolvers time to drop this pod
            # before SIGTERM starts the drain.
            preStop:
              exec:
                command: ["sleep", "5"]
          resources:
            requests:
              cpu: 500m
              memory: 256Mi
            limits:
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: limit-sets
              mountPath: /etc/jointlimits/limit-sets
              readOnly: true
            # The image's store volume; unused in read-only mode, but writable
            # so the root filesystem can stay read-only.
            - name: store
              mountPath: /var/lib/jointlimits
            - name: tmp
              mountPath: /tmp
      volumes:
        # Mounted as a directory (no subPath), so updates reach the pod.
        - name: limit-sets
          configMap:
            name: jointlimits-limit-sets
        - name: store
          emptyDir:
            sizeLimit: 64Mi
        - name: tmp
          emptyDir:
            sizeLimit: 64Mi
