# CPU workers: ingestion, codebook, register, evaluation (torch for the rasterizer's torch backend); the
# smoke stack also runs reconstruction (SfM) and detection on it. Build with BuildKit.
ARG BASE=python:3.11-slim
# the requirement lists alone, so that the dependency layer below is rebuilt only when they change
# (not on every edit of pyproject.toml's other tables)
FROM ${BASE} AS requirements
COPY pyproject.toml docker/requirements.py /tmp/build/
RUN python3 /tmp/build/requirements.py /tmp/build/pyproject.toml workers --only torch,torchvision > /tmp/build/torch.txt \
    && python3 /tmp/build/requirements.py /tmp/build/pyproject.toml workers --skip torch,torchvision > /tmp/build/requirements.txt

FROM ${BASE}
# torch's CPU build. Empty: torch from the configured index (PyPI's 2.14.1 is the CUDA 13.0 build,
# which runs on the CPU too but is ~4 GB larger)
ARG TORCH_INDEX=https://download.pytorch.org/whl/cpu
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 \
    VIRTUAL_ENV=/opt/venv PATH=/opt/venv/bin:$PATH
# the work folder exists in the image, owned by the service user, so that a fresh named volume
# mounted there inherits that owner; libegl1, libusb-1.0-0 and libudev1: open3d (the re-scan
# registration of the compare stage) links them
RUN apt-get update && apt-get install -y --no-install-recommends libgl1 libglib2.0-0 libegl1 libusb-1.0-0 libudev1 \
    && rm -rf /var/lib/apt/lists/* \
    && python3 -m venv /opt/venv \
    && useradd --create-home splatscan \
    && install -d -o splatscan -g splatscan /var/lib/splatscan /var/lib/splatscan/work
WORKDIR /app
# dependencies in one layer (torch at the version pyproject.toml pins, from TORCH_INDEX); the pip
# secret is mounted for the step only and never stored in a layer
COPY --from=requirements /tmp/build/torch.txt /tmp/build/requirements.txt /tmp/build/
RUN --mount=type=secret,id=pip.conf,target=/etc/pip.conf --mount=type=secret,id=pip-cert,target=/etc/pip-cert.pem \
    pip install ${TORCH_INDEX:+--index-url "$TORCH_INDEX"} -r /tmp/build/torch.txt \
    && pip install -r /tmp/build/requirements.txt && rm -r /tmp/build
RUN --mount=type=secret,id=pip.conf,target=/etc/pip.conf --mount=type=secret,id=pip-cert,target=/etc/pip-cert.pem --mount=type=bind,target=/tmp/src,rw \
    pip install "/tmp/src[workers]" \
    && python -c "import torch, pycolmap, open3d, services.worker, services.codebook.tasks"
USER splatscan
# the stage is chosen by the command: splatscan worker --stage <stage> (docker-compose.yml, deploy/)
CMD ["python", "-m", "splatscan", "worker", "--stage", "codebook"]
