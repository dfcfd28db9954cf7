# Settings shared by the API and the workers. Secrets (pepper, database and object-store
# credentials) come from the `splatscan-secrets` Secret: create it from .env.example's values:
#   kubectl -n splatscan create secret generic splatscan-secrets --from-env-file=.env
apiVersion: v1
kind: ConfigMap
metadata:
  name: splatscan-config
  namespace: splatscan
data:
  SPLATSCAN_ENVIRONMENT: production
  SPLATSCAN_BROKER_URL: redis://redis:6379/0
  SPLATSCAN_QUEUE_PREFIX: splatscan
  SPLATSCAN_VISIBILITY_TIMEOUT_S: "43200"
  SPLATSCAN_STORAGE__BACKEND: s3
  SPLATSCAN_STORAGE__ENDPOINT: minio:9000
  SPLATSCAN_STORAGE__BUCKET: splatscan
  SPLATSCAN_WORK_DIR: /var/lib/splatscan/work
