# At most one replica down at a time for voluntary disruptions (node drains,
# cluster upgrades); rolling updates are held to the same by the Deployment's
# maxUnavailable: 0.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: jointlimits
  labels:
    app.kubernetes.io/name: jointlimits
    app.kubernetes.io/component: server
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: jointlimits
      app.kubernetes.io/component: server
