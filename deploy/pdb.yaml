# Keep one replica serving through voluntary disruptions (node drains, upgrades).
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: gridplanner
spec:
  minAvailable: 1
  selector:
    matchLabels: {app: gridplanner}
