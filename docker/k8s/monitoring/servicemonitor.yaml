# For clusters with the Prometheus Operator (monitoring.coreos.com CRDs):
# scrape every replica behind the jointlimits Service (service.yaml's
# `metrics` port) every 15 s. Without the operator, the Deployment's
# prometheus.io/* pod annotations serve the same purpose. Kept out of
# kubeconform's run (its schema is the operator's CRD, not the API's);
# lint.py checks that it selects the Service and names its metrics port.
apiVersion: monitoring.coreos.com/v1
kind: ServiceMonitor
metadata:
  name: jointlimits
  labels:
    app.kubernetes.io/name: jointlimits
    app.kubernetes.io/component: server
spec:
  selector:
    matchLabels:
      app.kubernetes.io/name: jointlimits
      app.kubernetes.io/component: server
  endpoints:
    - port: metrics
      path: /metrics
      interval: 15s
      scrapeTimeout: 10s
