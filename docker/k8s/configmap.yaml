# The service's settings (docs/API.md, "Settings"). Replicas share hands through Redis: several pods
# cannot share one SQLite file, so UNIGRASP_REDIS_URL must point at a Redis this cluster runs.
# Thread settings live in deployment.yaml, next to the CPU limit they must match.
apiVersion: v1
kind: ConfigMap
metadata:
  name: unigrasp
  labels:
    app.kubernetes.io/name: unigrasp
data:
  UNIGRASP_REDIS_URL: redis://redis:6379/0
  UNIGRASP_DATA_DIR: /data
  UNIGRASP_MAX_QUEUE: "16"
  UNIGRASP_HAND_CACHE: "32"
  UNIGRASP_MAX_UPLOAD_MB: "50"
  UNIGRASP_MAX_POINTS: "20000"
  UNIGRASP_RETRY_AFTER_S: "1"
  UNIGRASP_WARM_UP: "true"
