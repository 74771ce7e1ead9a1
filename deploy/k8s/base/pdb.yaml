# Voluntary disruptions (node drains, upgrades) leave at least one replica serving.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: graspseg
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/component: server
