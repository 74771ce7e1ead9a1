# An example production overlay: its own namespace, the image from a registry, more replicas,
# two views per request, and an API key. `kubectl apply -k deploy/k8s/overlays/example`.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: robotics
resources:
  - ../../base
images:
  - name: localhost/graspseg
    newName: registry.example.com/robotics/graspseg
    newTag: 1.12.0
replicas:
  - name: graspseg
    count: 3
configMapGenerator:
  - name: graspseg-settings
    behavior: merge
    literals:
      - GRASPSEG_VIEWS=2
secretGenerator:
  # replace with your key source (sealed secret, external secrets); never commit a real key
  - name: graspseg-api-key
    literals:
      - api-key=change-me
generatorOptions:
  disableNameSuffixHash: false
patches:
  - path: resources.yaml
