# The limit sets every replica serves: one key per set, `<name>.json`, each
# the protobuf JSON mapping of jointlimits.v1.LimitSet (as in examples/). The
# Deployment mounts this read-only at /etc/jointlimits/limit-sets; change a
# set by changing this ConfigMap (kubectl apply), and every replica reloads
# it when the kubelet updates the mounted files (up to a minute or so).
# Each set carries its "version", raised with every change: replicas then
# report the same version for the same content (without one, each replica
# counts the changes it saw itself).
# Make it from limit-set files with:
#   kubectl create configmap jointlimits-limit-sets \
#     --from-file=examples/human_skeleton.json [--from-file=MORE.json ...] \
#     --dry-run=client -o yaml
# A ConfigMap holds at most 1 MiB.
apiVersion: v1
kind: ConfigMap
metadata:
  name: jointlimits-limit-sets
  labels:
    app.kubernetes.io/name: jointlimits
    app.kubernetes.io/component: limit-sets
data:
  human_skeleton.json: |
    {
      "name": "human_skeleton",
      "version": "1",
      "joints": [
        {
          "joint": "spine",
          "polygon": {
            "vertices": [
              {"polarDeg": 35.0, "azimuthDeg": 0.0},
              {"polarDeg": 45.3, "azimuthDeg": 45.0},
              {"polarDeg": 80.0, "azimuthDeg": 90.0},
              {"polarDeg": 45.3, "azimuthDeg": 135.0},
              {"polarDeg": 35.0, "azimuthDeg": 180.0},
              {"polarDeg": 28.8, "azimuthDeg": 225.0},
              {"polarDeg": 25.0, "azimuthDeg": 270.0},
              {"polarDeg": 28.8, "azimuthDeg": 315.0}
            ]
          },
          "twist": {"minDeg": -45.0, "maxDeg": 45.0}
        },
        {
          "joint": "neck",
          "ellipse": {"halfAngleXDeg": 45.0, "halfAngleYDeg": 45.0},
          "twist": {"minDeg": -60.0, "maxDeg": 60.0}
        },
        {
          "joint": "l_shoulder",
          "polygon": {
            "vertices": [
              {"polarDeg": 170.0, "azimuthDeg": 0.0},
              {"polarDeg": 170.0, "azimuthDeg": 45.0},
              {"polarDeg": 170.0, "azimuthDeg": 90.0},
              {"polarDeg": 55.1, "azimuthDeg": 135.0},
              {"polarDeg": 40.0, "azimuthDeg": 180.0},
              {"polarDeg": 47.1, "azimuthDeg": 225.0},
              {"polarDeg": 60.0, "azimuthDeg": 270.0},
              {"polarDeg": 80.0, "azimuthDeg": 315.0}
            ]
          },
          "twist": {"minDeg": -90.0, "maxDeg": 70.0}
        },
        {
          "joint": "l_elbow",
          "polygon": {
            "vertices": [
              {"polarDeg": 5.0, "azimuthDeg": 0.0},
              {"polarDeg": 150.0, "azimuthDeg": 80.0},
              {"polarDeg": 150.0, "azimuthDeg": 100.0},
              {"polarDeg": 5.0, "azimuthDeg": 180.0},
              {"polarDeg": 5.0, "azimuthDeg": 270.0}
            ]
          },
          "twist": {"minDeg": -80.0, "maxDeg": 80.0}
        },
        {
          "joint": "l_wrist",
          "polygon": {
            "vertices": [
              {"polarDeg": 20.0, "azimuthDeg": 0.0},
              {"polarDeg": 27.4, "azimuthDeg": 45.0},
              {"polarDeg": 80.0, "azimuthDeg": 90.0},
              {"polarDeg": 39.7, "azimuthDeg": 135.0},
              {"polarDeg": 30.0, "azimuthDeg": 180.0},
              {"polarDeg": 39.0, "azimuthDeg": 225.0},
              {"polarDeg": 70.0, "azimuthDeg": 270.0},
              {"polarDeg": 27.2, "azimuthDeg": 315.0}
            ]
          },
          "twist": {"minDeg": -10.0, "maxDeg": 10.0}
        },
        {
          "joint": "r_shoulder",
          "polygon": {
            "vertices": [
              {"polarDeg": 40.0, "azimuthDeg": 0.0},
              {"polarDeg": 55.1, "azimuthDeg": 45.0},
              {"polarDeg": 170.0, "azimuthDeg": 90.0},
              {"polarDeg": 170.0, "azimuthDeg": 135.0},
              {"polarDeg": 170.0, "azimuthDeg": 180.0},
              {"polarDeg": 80.0, "azimuthDeg": 225.0},
              {"polarDeg": 60.0, "azimuthDeg": 270.0},
              {"polarDeg": 47.1, "azimuthDeg": 315.0}
            ]
          },
          "twist": {"minDeg": -70.0, "maxDeg": 90.0}
        },
        {
          "joint": "r_elbow",
          "polygon": {
            "vertices": [
              {"polarDeg": 5.0, "azimuthDeg": 0.0},
              {"polarDeg": 150.0, "azimuthDeg": 80.0},
              {"polarDeg": 150.0, "azimuthDeg": 100.0},
              {"polarDeg": 5.0, "azimuthDeg": 180.0},
              {"polarDeg": 5.0, "azimuthDeg": 270.0}
            ]
          },
          "twist": {"minDeg": -80.0, "maxDeg": 80.0}
        },
        {
          "joint": "r_wrist",
          "polygon": {
            "vertices": [
              {"polarDeg": 30.0, "azimuthDeg": 0.0},
              {"polarDeg": 39.7, "azimuthDeg": 45.0},
              {"polarDeg": 80.0, "azimuthDeg": 90.0},
              {"polarDeg": 27.4, "azimuthDeg": 135.0},
              {"polarDeg": 20.0, "azimuthDeg": 180.0},
              {"polarDeg": 27.2, "azimuthDeg": 225.0},
              {"polarDeg": 70.0, "azimuthDeg": 270.0},
              {"polarDeg": 39.0, "azimuthDeg": 315.0}
            ]
          },
          "twist": {"minDeg": -10.0, "maxDeg": 10.0}
        },
        {
          "joint": "l_hip",
          "polygon": {
            "vertices": [
              {"polarDeg": 45.0, "azimuthDeg": 0.0},
              {"polarDeg": 59.6, "azimuthDeg": 45.0},
              {"polarDeg": 120.0, "azimuthDeg": 90.0},
              {"polarDeg": 41.2, "azimuthDeg": 135.0},
              {"polarDeg": 30.0, "azimuthDeg": 180.0},
              {"polarDeg": 30.0, "azimuthDeg": 225.0},
              {"polarDeg": 30.0, "azimuthDeg": 270.0},
              {"polarDeg": 35.3, "azimuthDeg": 315.0}
            ]
          },
          "twist": {"minDeg": -45.0, "maxDeg": 45.0}
        },
        {
          "joint": "l_knee",
          "polygon": {
            "vertices": [
              {"polarDeg": 5.0, "azimuthDeg": 0.0},
              {"polarDeg": 135.0, "azimuthDeg": 80.0},
              {"polarDeg": 135.0, "azimuthDeg": 100.0},
              {"polarDeg": 5.0, "azimuthDeg": 180.0},
              {"polarDeg": 5.0, "azimuthDeg": 270.0}
            ]
          },
          "twist": {"minDeg": -20.0, "maxDeg": 20.0}
        },
        {
          "joint": "l_ankle",
          "polygon": {
            "vertices": [
              {"polarDeg": 15.0, "azimuthDeg": 0.0},
              {"polarDeg": 20.3, "azimuthDeg": 45.0},
              {"polarDeg": 50.0, "azimuthDeg": 90.0},
              {"polarDeg": 20.3, "azimuthDeg": 135.0},
              {"polarDeg": 15.0, "azimuthDeg": 180.0},
              {"polarDeg": 17.0, "azimuthDeg": 225.0},
              {"polarDeg": 20.0, "azimuthDeg": 270.0},
              {"polarDeg": 17.0, "azimuthDeg": 315.0}
            ]
          },
          "twist": {"minDeg": -35.0, "maxDeg": 15.0}
        },
        {
          "joint": "r_hip",
          "polygon": {
            "vertices": [
              {"polarDeg": 30.0, "azimuthDeg": 0.0},
              {"polarDeg": 41.2, "azimuthDeg": 45.0},
              {"polarDeg": 120.0, "azimuthDeg": 90.0},
              {"polarDeg": 59.6, "azimuthDeg": 135.0},
              {"polarDeg": 45.0, "azimuthDeg": 180.0},
              {"polarDeg": 35.3, "azimuthDeg": 225.0},
              {"polarDeg": 30.0, "azimuthDeg": 270.0},
              {"polarDeg": 30.0, "azimuthDeg": 315.0}
            ]
          },
          "twist": {"minDeg": -45.0, "maxDeg": 45.0}
        },
        {
          "joint": "r_knee",
          "polygon": {
            "vertices": [
              {"polarDeg": 5.0, "azimuthDeg": 0.0},
              {"polarDeg": 135.0, "azimuthDeg": 80.0},
              {"polarDeg": 135.0, "azimuthDeg": 100.0},
              {"polarDeg": 5.0, "azimuthDeg": 180.0},
              {"polarDeg": 5.0, "azimuthDeg": 270.0}
            ]
          },
          "twist": {"minDeg": -20.0, "maxDeg": 20.0}
        },
        {
          "joint": "r_ankle",
          "polygon": {
            "vertices": [
              {"polarDeg": 15.0, "azimuthDeg": 0.0},
              {"polarDeg": 20.3, "azimuthDeg": 45.0},
              {"polarDeg": 50.0, "azimuthDeg": 90.0},
              {"polarDeg": 20.3, "azimuthDeg": 135.0},
              {"polarDeg": 15.0, "azimuthDeg": 180.0},
              {"polarDeg": 17.0, "azimuthDeg": 225.0},
              {"polarDeg": 20.0, "azimuthDeg": 270.0},
              {"polarDeg": 17.0, "azimuthDeg": 315.0}
            ]
          },
          "twist": {"minDeg": -15.0, "maxDeg": 35.0}
        }
      ]
    }
