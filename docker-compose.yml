# The distributed deployment: `cp .env.example .env && docker compose up -d`, then
# `docker compose exec api splatscan keys create --org NAME`. Workers scale on their own:
# `docker compose up -d --scale detection=2`. Images: `bash scripts/images.sh [--cuda]` (or
# `docker compose build`; BuildKit). Only the API and the object store's S3 API are published;
# Redis, PostgreSQL, Flower and the MinIO console are reachable from the stack's network only.
# docs/deployment.md: every variable below, the smoke test (scripts/compose-smoke.sh).
x-settings: &settings
  env_file: ${SPLATSCAN_ENV_FILE:-.env}
  environment:
    SPLATSCAN_DATABASE_URL: postgresql+psycopg://${POSTGRES_USER:-splatscan}:${POSTGRES_PASSWORD:-splatscan}@postgres:5432/${POSTGRES_DB:-splatscan}
    SPLATSCAN_BROKER_URL: redis://redis:6379/0
    SPLATSCAN_STORAGE__BACKEND: s3
    SPLATSCAN_STORAGE__ENDPOINT: minio:9000
    # the app's own object-store user (minio-init gives it a policy limited to the bucket), never root
    SPLATSCAN_STORAGE__ACCESS_KEY: ${MINIO_APP_USER:-splatscan-app}
    SPLATSCAN_STORAGE__SECRET_KEY: ${MINIO_APP_PASSWORD:-splatscan-app-secret}
    SPLATSCAN_STORAGE__BUCKET: ${SPLATSCAN_BUCKET:-splatscan}
    # .env also holds the object store's root credentials: keep them out of the app's containers
    MINIO_ROOT_USER: ""
    MINIO_ROOT_PASSWORD: ""
  restart: unless-stopped

x-worker: &worker
  <<: *settings
  depends_on:
    migrate: {condition: service_completed_successfully}
    redis: {condition: service_healthy}
    minio-init: {condition: service_completed_successfully}
  volumes:
    - work:/var/lib/splatscan/work
  stop_grace_period: 60s   # acks_late: an interrupted task is redelivered, not lost

x-gpu: &gpu
  deploy:
    resources:
      reservations:
        devices:
          - driver: nvidia
            count: 1
            capabilities: [gpu]

services:
  api:
    <<: *settings
    build: {context: ., dockerfile: docker/api.Dockerfile}
    image: splatscan/api:latest
    command: ["python", "-m", "services.api", "--host", "0.0.0.0", "--port", "8000", "--workers", "2"]
    ports: ["${SPLATSCAN_API_PUBLISH:-8000}:8000"]
    depends_on:
      migrate: {condition: service_completed_successfully}
      redis: {condition: service_healthy}
      minio-init: {condition: service_completed_successfully}
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://localhost:8000/health')"]
      interval: 10s

  migrate:
    <<: *settings
    image: splatscan/api:latest
    build: {context: ., dockerfile: docker/api.Dockerfile}
    command: ["python", "-m", "splatscan.infra.migrate"]
    restart: "no"
    depends_on:
      postgres: {condition: service_healthy}

  # BEGIN stage workers: written by `python -m splatscan.infra.deploy_files` from splatscan/stages.py
  ingestion:
    # the 360° video → frames → 8 perspective views per frame
    <<: *worker
    build: {context: ., dockerfile: docker/worker-cpu.Dockerfile}
    image: splatscan/worker-cpu:latest
    command: ["python", "-m", "splatscan", "worker", "--stage", "ingestion"]

  reconstruction:
    # SfM + 3D Gaussian Splatting training, hours on a large building
    <<: [*worker, *gpu]
    build: {context: ., dockerfile: docker/worker-cuda.Dockerfile}
    image: splatscan/worker-cuda:latest
    command: ["python", "-m", "splatscan", "worker", "--stage", "reconstruction"]

  detection:
    # OWLv2 + SAM masks for every view
    <<: [*worker, *gpu]
    image: splatscan/worker-cuda:latest
    command: ["python", "-m", "splatscan", "worker", "--stage", "detection"]
    volumes:
      - work:/var/lib/splatscan/work
      - ${SPLATSCAN_MODELS_DIR:-./models}:/models:ro

  codebook:
    # the 3D object codebook, tens of minutes
    <<: *worker
    image: splatscan/worker-cpu:latest
    command: ["python", "-m", "splatscan", "worker", "--stage", "codebook"]

  register:
    # storeys, rooms, asset placements, evidence crops; minutes
    <<: *worker
    image: splatscan/worker-cpu:latest
    command: ["python", "-m", "splatscan", "worker", "--stage", "register"]

  checks:
    # fire-safety rules on the register and the walkable floor; a minute or two
    <<: *worker
    image: splatscan/worker-cpu:latest
    command: ["python", "-m", "splatscan", "worker", "--stage", "checks"]

  evaluation:
    # metrics against ground truth
    <<: *worker
    image: splatscan/worker-cpu:latest
    command: ["python", "-m", "splatscan", "worker", "--stage", "evaluation"]

  compare:
    # a re-scan aligned to its baseline and its assets matched, docs/rescans.md; about a minute
    <<: *worker
    image: splatscan/worker-cpu:latest
    command: ["python", "-m", "splatscan", "worker", "--stage", "compare"]

  design_check:
    # the scan against its IFC design model, docs/design-check.md; a minute or two
    <<: *worker
    image: splatscan/worker-cpu:latest
    command: ["python", "-m", "splatscan", "worker", "--stage", "design_check"]

  # END stage workers

  watchdog:
    # marks stage runs whose worker died as failed (resumable) and re-sends lost queue messages
    <<: *settings
    image: splatscan/api:latest
    command: ["python", "-m", "splatscan", "watchdog"]
    depends_on:
      migrate: {condition: service_completed_successfully}
      redis: {condition: service_healthy}

  flower:
    # the queue monitor; not published. Reach it through an SSH tunnel or a reverse proxy, and set
    # FLOWER_BASIC_AUTH=user:password in .env to make it ask for a login
    <<: *settings
    image: splatscan/api:latest
    command: ["celery", "-A", "splatscan.infra.queue:celery_app", "flower", "--port=5555"]
    expose: ["5555"]
    depends_on:
      redis: {condition: service_healthy}

  redis:
    image: ${SPLATSCAN_REDIS_IMAGE:-redis:7-alpine}
    command: ["redis-server", "--appendonly", "yes"]
    volumes: [redis:/data]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
    restart: unless-stopped

  postgres:
    image: ${SPLATSCAN_POSTGRES_IMAGE:-postgres:16-alpine}
    environment:
      POSTGRES_USER: ${POSTGRES_USER:-splatscan}
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:-splatscan}
      POSTGRES_DB: ${POSTGRES_DB:-splatscan}
    volumes: [postgres:/var/lib/postgresql/data]
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U $${POSTGRES_USER}"]
      interval: 5s
    restart: unless-stopped

  minio:
    image: minio/minio:latest
    command: ["server", "/data"]
    environment:
      MINIO_ROOT_USER: ${MINIO_ROOT_USER:-splatscan}
      MINIO_ROOT_PASSWORD: ${MINIO_ROOT_PASSWORD:-splatscan-secret}
    ports: ["${SPLATSCAN_S3_PUBLISH:-9000}:9000"]
    volumes: [minio:/data]
    healthcheck:
      test: ["CMD", "mc", "ready", "local"]
      interval: 5s
    restart: unless-stopped

  minio-init:
    # the bucket, and the app's user with a policy that reaches that bucket only
    image: minio/mc:latest
    depends_on:
      minio: {condition: service_healthy}
    entrypoint: ["/bin/sh", "-c"]
    command:
      - >-
        set -e;
        mc alias set root http://minio:9000 "$${MINIO_ROOT_USER}" "$${MINIO_ROOT_PASSWORD}";
        mc mb --ignore-existing "root/$${BUCKET}";
        printf '{"Version":"2012-10-17","Statement":[{"Effect":"Allow","Action":["s3:GetBucketLocation","s3:ListBucket","s3:ListBucketMultipartUploads"],"Resource":["arn:aws:s3:::%s"]},{"Effect":"Allow","Action":["s3:GetObject","s3:PutObject","s3:DeleteObject","s3:AbortMultipartUpload","s3:ListMultipartUploadParts"],"Resource":["arn:aws:s3:::%s/*"]}]}'
        "$${BUCKET}" "$${BUCKET}" > /tmp/app-policy.json;
        mc admin policy create root splatscan-app /tmp/app-policy.json;
        mc admin user add root "$${APP_ACCESS_KEY}" "$${APP_SECRET_KEY}";
        mc admin policy attach root splatscan-app --user "$${APP_ACCESS_KEY}"
        || mc admin user info root "$${APP_ACCESS_KEY}" | grep -q splatscan-app
    environment:
      MINIO_ROOT_USER: ${MINIO_ROOT_USER:-splatscan}
      MINIO_ROOT_PASSWORD: ${MINIO_ROOT_PASSWORD:-splatscan-secret}
      APP_ACCESS_KEY: ${MINIO_APP_USER:-splatscan-app}
      APP_SECRET_KEY: ${MINIO_APP_PASSWORD:-splatscan-app-secret}
      BUCKET: ${SPLATSCAN_BUCKET:-splatscan}
    restart: "no"

volumes:
  work:
  redis:
  postgres:
  minio:
