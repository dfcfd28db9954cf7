# The distributed deployment: `cp .env.example .env && docker compose up -d`, then
# `docker compose exec api splatscan keys create --org NAME`. Workers scale on their own:
# `docker compose up -d --scale detection=2`.
x-settings: &settings
  env_file: .env
  environment:
    SPLATSCAN_DATABASE_URL: postgresql+psycopg://${POSTGRES_USER:-splatscan}:${POSTGRES_PASSWORD:-splatscan}@postgres:5432/${POSTGRES_DB:-splatscan}
    SPLATSCAN_BROKER_URL: redis://redis:6379/0
    SPLATSCAN_STORAGE__BACKEND: s3
    SPLATSCAN_STORAGE__ENDPOINT: minio:9000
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
    command: ["uvicorn", "services.api.app:app", "--host", "0.0.0.0", "--port", "8000", "--workers", "2"]
    ports: ["8000:8000"]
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

  ingestion:
    <<: *worker
    build: {context: ., dockerfile: docker/worker-cpu.Dockerfile}
    image: splatscan/worker-cpu:latest
    command: ["python", "-m", "services.ingestion"]

  reconstruction:
    <<: [*worker, *gpu]
    build: {context: ., dockerfile: docker/worker-cuda.Dockerfile}
    image: splatscan/worker-cuda:latest
    command: ["python", "-m", "services.reconstruction"]

  detection:
    <<: [*worker, *gpu]
    image: splatscan/worker-cuda:latest
    command: ["python", "-m", "services.detection"]
    volumes:
      - work:/var/lib/splatscan/work
      - ${SPLATSCAN_MODELS_DIR:-./models}:/models:ro

  codebook:
    <<: *worker
    image: splatscan/worker-cpu:latest
    command: ["python", "-m", "services.codebook"]

  evaluation:
    <<: *worker
    image: splatscan/worker-cpu:latest
    command: ["python", "-m", "services.evaluation"]

  watchdog:
    # marks stage runs whose worker died as failed (resumable) and re-sends lost queue messages
    <<: *settings
    image: splatscan/api:latest
    command: ["python", "-m", "splatscan", "watchdog"]
    depends_on:
      migrate: {condition: service_completed_successfully}
      redis: {condition: service_healthy}

  flower:
    <<: *settings
    image: splatscan/api:latest
    command: ["celery", "-A", "splatscan.infra.queue:celery_app", "flower", "--port=5555"]
    ports: ["5555:5555"]
    depends_on:
      redis: {condition: service_healthy}

  redis:
    image: redis:7-alpine
    command: ["redis-server", "--appendonly", "yes"]
    volumes: [redis:/data]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s

  postgres:
    image: postgres:16-alpine
    environment:
      POSTGRES_USER: ${POSTGRES_USER:-splatscan}
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:-splatscan}
      POSTGRES_DB: ${POSTGRES_DB:-splatscan}
    volumes: [postgres:/var/lib/postgresql/data]
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U $${POSTGRES_USER}"]
      interval: 5s

  minio:
    image: minio/minio:latest
    command: ["server", "/data", "--console-address", ":9001"]
    environment:
      MINIO_ROOT_USER: ${MINIO_ROOT_USER:-splatscan}
      MINIO_ROOT_PASSWORD: ${MINIO_ROOT_PASSWORD:-splatscan-secret}
    ports: ["9000:9000", "9001:9001"]
    volumes: [minio:/data]
    healthcheck:
      test: ["CMD", "mc", "ready", "local"]
      interval: 5s

  minio-init:
    image: minio/mc:latest
    depends_on:
      minio: {condition: service_healthy}
    entrypoint: ["/bin/sh", "-c"]
    command:
      - mc alias set local http://minio:9000 "$${MINIO_ROOT_USER}" "$${MINIO_ROOT_PASSWORD}"
        && mc mb --ignore-existing local/$${SPLATSCAN_STORAGE__BUCKET:-splatscan}
    environment:
      MINIO_ROOT_USER: ${MINIO_ROOT_USER:-splatscan}
      MINIO_ROOT_PASSWORD: ${MINIO_ROOT_PASSWORD:-splatscan-secret}
      SPLATSCAN_STORAGE__BUCKET: splatscan
    restart: "no"

volumes:
  work:
  redis:
  postgres:
  minio:
