# Offline labelling: `kubectl apply -k deploy/k8s/batch` runs graspseg-segment over the file list
# in the ConfigMap, one shard per pod of an Indexed Job.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/name: graspseg
resources:
  - job.yaml
configMapGenerator:
  - name: graspseg-batch-files
    files:
      - files.txt
