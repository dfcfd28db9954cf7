# The smoke stack's object store: moto's S3 server in place of MinIO (whose server cannot be
# obtained on every build machine), plus s3-init.py, which stands in for minio-init.
ARG BASE=python:3.11-slim
FROM ${BASE}
ARG MOTO="moto[server]>=5"
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 \
    VIRTUAL_ENV=/opt/venv PATH=/opt/venv/bin:$PATH
RUN --mount=type=secret,id=pip.conf,target=/etc/pip.conf --mount=type=secret,id=pip-cert,target=/etc/pip-cert.pem \
    python3 -m venv /opt/venv && pip install "$MOTO" && useradd --create-home moto
COPY docker/s3-init.py /usr/local/bin/s3-init.py
USER moto
EXPOSE 9000
CMD ["python", "-m", "moto.server", "-H", "0.0.0.0", "-p", "9000"]
