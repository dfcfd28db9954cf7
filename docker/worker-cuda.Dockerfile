# GPU workers: reconstruction (COLMAP SfM + 3DGS with gsplat) and detection (OWLv2 + SAM).
# torch 2.14.1 is published for CUDA 12.6, 13.0 and 13.2 (docs/deployment.md); this image uses
# the CUDA 13.0 build (NVIDIA driver >= 580). For older drivers build with
#   --build-arg BASE=nvidia/cuda:12.6.3-cudnn-devel-ubuntu22.04 --build-arg TORCH_INDEX=https://download.pytorch.org/whl/cu126
ARG BASE=nvidia/cuda:13.0.1-cudnn-devel-ubuntu22.04
FROM ${BASE}
ARG TORCH_INDEX=https://download.pytorch.org/whl/cu130
ENV DEBIAN_FRONTEND=noninteractive PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 TORCH_CUDA_ARCH_LIST="8.0;8.6;8.9;9.0" \
    VIRTUAL_ENV=/opt/venv PATH=/opt/venv/bin:$PATH
RUN apt-get update && apt-get install -y --no-install-recommends software-properties-common \
    && add-apt-repository ppa:deadsnakes/ppa && apt-get update \
    && apt-get install -y --no-install-recommends python3.11 python3.11-dev python3.11-venv \
       libgl1 libglib2.0-0 libegl1 libusb-1.0-0 libudev1 git build-essential \
    && rm -rf /var/lib/apt/lists/* \
    && python3.11 -m venv /opt/venv \
    && useradd --create-home splatscan \
    && install -d -o splatscan -g splatscan /var/lib/splatscan /var/lib/splatscan/work
WORKDIR /app
RUN --mount=type=secret,id=pip.conf,target=/etc/pip.conf --mount=type=secret,id=pip-cert,target=/etc/pip-cert.pem \
    --mount=type=bind,source=pyproject.toml,target=/tmp/build/pyproject.toml \
    --mount=type=bind,source=docker/requirements.py,target=/tmp/build/requirements.py \
    python /tmp/build/requirements.py /tmp/build/pyproject.toml workers --only torch,torchvision > /tmp/torch.txt \
    && python /tmp/build/requirements.py /tmp/build/pyproject.toml workers --skip torch,torchvision > /tmp/requirements.txt \
    && pip install ${TORCH_INDEX:+--index-url "$TORCH_INDEX"} -r /tmp/torch.txt \
    && pip install -r /tmp/requirements.txt \
    && pip install gsplat \
    && rm /tmp/torch.txt /tmp/requirements.txt
RUN --mount=type=secret,id=pip.conf,target=/etc/pip.conf --mount=type=secret,id=pip-cert,target=/etc/pip-cert.pem --mount=type=bind,target=/tmp/src,rw \
    pip install "/tmp/src[workers]"
USER splatscan
# the stage is chosen by the command: splatscan worker --stage <stage> (docker-compose.yml, deploy/)
CMD ["python", "-m", "splatscan", "worker", "--stage", "detection"]
