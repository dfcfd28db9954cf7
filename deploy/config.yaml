# Settings shared by the API, the migration Job, the watchdog and the stage workers. Every
# endpoint is a Service of this namespace (or your managed service's host), never localhost.
# Secrets (pepper, database URL, object-store keys, PostgreSQL and MinIO root credentials) come
# from the `splatscan-secrets` Secret, which is NOT part of this kustomization: create it from
# deploy/secrets.env.example (docs/kubernetes.md), so that `kubectl apply -k` never overwrites
# real credentials with placeholders.
apiVersion: v1
kind: ConfigMap
metadata:
  name: splatscan-config
  namespace: splatscan
data:
  SPLATSCAN_ENVIRONMENT: production
  # the KEDA triggers in worker-*.yaml name the same Redis (host, port and database index)
  SPLATSCAN_BROKER_URL: redis://redis:6379/0
  SPLATSCAN_QUEUE_PREFIX: splatscan
  # Redis redelivers an unacknowledged task after this long: above the longest stage (3DGS
  # training runs hours). The workers' termination grace and Job deadline are at least this.
  SPLATSCAN_VISIBILITY_TIMEOUT_S: "43200"
  SPLATSCAN_HEARTBEAT_S: "30"
  SPLATSCAN_WATCHDOG_STALE_S: "600"
  SPLATSCAN_STORAGE__BACKEND: s3
  SPLATSCAN_STORAGE__ENDPOINT: minio:9000
  SPLATSCAN_STORAGE__BUCKET: splatscan
  # host[:port] that clients outside the cluster use for pre-signed upload/download URLs:
  # the object store's public name (an Ingress to the minio Service, or your S3 endpoint)
  SPLATSCAN_STORAGE__PUBLIC_ENDPOINT: objects.splatscan.example.com
  SPLATSCAN_WORK_DIR: /var/lib/splatscan/work
  # the detector's weights, in the splatscan-models volume the detection workers mount at
  # /models (docs/kubernetes.md); the API refuses OWLv2 + SAM jobs while these are unset
  SPLATSCAN_DETECTION__OWLV2: /models/owlv2
  SPLATSCAN_DETECTION__SAM: /models/sam_vit_h_4b8939.pth
