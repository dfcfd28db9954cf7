# The API (and the migrate, watchdog and flower services): FastAPI + the library's core
# dependencies, no torch (it enqueues by task name). Build with BuildKit (docker compose build,
# or scripts/images.sh, which also passes this machine's pip configuration in as a secret).
ARG BASE=python:3.11-slim
# the requirement list alone, so that the dependency layer below is rebuilt only when it changes
FROM ${BASE} AS requirements
COPY pyproject.toml docker/requirements.py /tmp/build/
RUN python3 /tmp/build/requirements.py /tmp/build/pyproject.toml api > /tmp/build/requirements.txt

FROM ${BASE}
ARG FLOWER="flower>=2.0"
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 \
    VIRTUAL_ENV=/opt/venv PATH=/opt/venv/bin:$PATH
# the work folder exists in the image, owned by the service user, so that a fresh named volume
# mounted there inherits that owner
RUN apt-get update && apt-get install -y --no-install-recommends libgl1 libglib2.0-0 \
    && rm -rf /var/lib/apt/lists/* \
    && python3 -m venv /opt/venv \
    && useradd --create-home splatscan \
    && install -d -o splatscan -g splatscan /var/lib/splatscan /var/lib/splatscan/work
WORKDIR /app
# dependencies first (this layer changes only with the requirement list); the secret is mounted for
# the step only and never stored in a layer
COPY --from=requirements /tmp/build/requirements.txt /tmp/build/
RUN --mount=type=secret,id=pip.conf,target=/etc/pip.conf --mount=type=secret,id=pip-cert,target=/etc/pip-cert.pem \
    pip install -r /tmp/build/requirements.txt "$FLOWER" && rm -r /tmp/build
# then the project itself, from a throw-away copy of the context (".[api]": already satisfied)
RUN --mount=type=secret,id=pip.conf,target=/etc/pip.conf --mount=type=secret,id=pip-cert,target=/etc/pip-cert.pem --mount=type=bind,target=/tmp/src,rw \
    pip install "/tmp/src[api]" && python -c "import services.api.app, splatscan.infra.migrate, flower"
USER splatscan
EXPOSE 8000
CMD ["python", "-m", "services.api", "--host", "0.0.0.0", "--port", "8000", "--workers", "2"]
