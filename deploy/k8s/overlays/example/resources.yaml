# Two views double the forward passes: more CPU, same memory.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: graspseg
spec:
  template:
    spec:
      containers:
        - name: graspseg
          resources:
            requests:
              cpu: "3"
