# One request keeps about 1.5 cores busy (mesh on one, the forward on two): scale on CPU before
# the queue fills and /readyz turns replicas away.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: graspseg
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: graspseg
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
