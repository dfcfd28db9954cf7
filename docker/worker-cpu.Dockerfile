# CPU workers: ingestion, codebook, evaluation (torch CPU build for the rasterizer's torch backend).
FROM python:3.11-slim
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1
RUN apt-get update && apt-get install -y --no-install-recommends libgl1 libglib2.0-0 ffmpeg \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /app
RUN pip install --index-url https://download.pytorch.org/whl/cpu torch==2.14.1 torchvision==0.29.1
COPY pyproject.toml README.md ./
COPY shared ./shared
COPY services ./services
RUN pip install ".[workers]"
RUN useradd --create-home splatscan && mkdir -p /var/lib/splatscan && chown splatscan /var/lib/splatscan
USER splatscan
# the stage is chosen by the command: python -m services.<stage>
CMD ["python", "-m", "services.codebook"]
