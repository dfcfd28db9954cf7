# GPU workers: reconstruction (COLMAP SfM + 3DGS with gsplat) and detection (OWLv2 + SAM).
FROM nvidia/cuda:12.4.1-cudnn-devel-ubuntu22.04
ENV DEBIAN_FRONTEND=noninteractive PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 \
    TORCH_CUDA_ARCH_LIST="8.0;8.6;8.9;9.0"
RUN apt-get update && apt-get install -y --no-install-recommends software-properties-common \
    && add-apt-repository ppa:deadsnakes/ppa && apt-get update \
    && apt-get install -y --no-install-recommends python3.11 python3.11-dev python3.11-venv \
       libgl1 libglib2.0-0 ffmpeg git build-essential \
    && rm -rf /var/lib/apt/lists/*
RUN python3.11 -m venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH
WORKDIR /app
RUN pip install --index-url https://download.pytorch.org/whl/cu124 torch==2.14.1 torchvision==0.29.1
RUN pip install gsplat
COPY pyproject.toml README.md ./
COPY shared ./shared
COPY services ./services
RUN pip install ".[workers]"
RUN useradd --create-home splatscan && mkdir -p /var/lib/splatscan && chown splatscan /var/lib/splatscan
USER splatscan
CMD ["python", "-m", "services.detection"]
