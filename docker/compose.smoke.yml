# The smoke stack of scripts/compose-smoke.sh: docker-compose.yml as shipped, with
#   - minio -> moto's S3 server (MinIO's server cannot be obtained where the smoke test runs) and
#     minio-init -> the bucket made on it with the app's keys (moto has no users or policies);
#   - reconstruction, detection -> the same workers on the CPU image without a GPU reservation
#     (reconstruction-cpu, detection-cpu). An override can add to a service's device reservations
#     but not remove them, so the GPU services are parked in the profile "gpu".
# Everything else (api, migrate, the CPU workers, watchdog, flower, redis, postgres, the volumes)
# is the shipped definition. Ports: 127.0.0.1 only (docker/compose.smoke.env).
#   docker-compose -f docker-compose.yml -f docker/compose.smoke.yml up -d
x-cpu-worker: &cpu-worker   # docker-compose.yml's x-worker (anchors do not cross files)
  image: splatscan/worker-cpu:latest
  env_file: ${SPLATSCAN_ENV_FILE:-.env}
  environment:
    SPLATSCAN_DATABASE_URL: postgresql+psycopg://${POSTGRES_USER:-splatscan}:${POSTGRES_PASSWORD:-splatscan}@postgres:5432/${POSTGRES_DB:-splatscan}
    SPLATSCAN_BROKER_URL: redis://redis:6379/0
    SPLATSCAN_STORAGE__BACKEND: s3
    SPLATSCAN_STORAGE__ENDPOINT: minio:9000
    SPLATSCAN_STORAGE__ACCESS_KEY: ${MINIO_APP_USER:-splatscan-app}
    SPLATSCAN_STORAGE__SECRET_KEY: ${MINIO_APP_PASSWORD:-splatscan-app-secret}
    SPLATSCAN_STORAGE__BUCKET: ${SPLATSCAN_BUCKET:-splatscan}
    MINIO_ROOT_USER: ""
    MINIO_ROOT_PASSWORD: ""
  restart: unless-stopped
  depends_on:
    migrate: {condition: service_completed_successfully}
    redis: {condition: service_healthy}
    minio-init: {condition: service_completed_successfully}
  volumes:
    - work:/var/lib/splatscan/work
  stop_grace_period: 60s

services:
  minio:
    image: splatscan/s3-moto:latest
    command: ["python", "-m", "moto.server", "-H", "0.0.0.0", "-p", "9000"]
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://localhost:9000/')"]

  minio-init:
    image: splatscan/s3-moto:latest
    entrypoint: ["python", "/usr/local/bin/s3-init.py"]
    command: ["http://minio:9000"]

  reconstruction:
    profiles: ["gpu"]

  detection:
    profiles: ["gpu"]

  reconstruction-cpu:
    <<: *cpu-worker
    command: ["python", "-m", "splatscan", "worker", "--stage", "reconstruction"]

  detection-cpu:
    <<: *cpu-worker
    command: ["python", "-m", "splatscan", "worker", "--stage", "detection"]
    volumes:
      - work:/var/lib/splatscan/work
      - ${SPLATSCAN_MODELS_DIR:-./models}:/models:ro
