# The service's settings (GRASPSEG_*, see the README's settings table). The API key is not here:
# it comes from the Secret `graspseg-api-key` (key `api-key`) when that exists.
apiVersion: v1
kind: ConfigMap
metadata:
  name: graspseg-settings
data:
  GRASPSEG_HOST: "0.0.0.0"
  GRASPSEG_PORT: "8000"
  GRASPSEG_TORCH_THREADS: "2"
  GRASPSEG_MAX_CONCURRENCY: "2"
  GRASPSEG_MAX_QUEUE: "16"
  GRASPSEG_MAX_UPLOAD_BYTES: "67108864"
  GRASPSEG_MAX_POINTS: "500000"
