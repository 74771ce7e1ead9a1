# CPU-only image of the graspseg service with the shipped weights baked in.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    GRASPSEG_HOST=0.0.0.0 \
    GRASPSEG_PORT=8000

WORKDIR /srv/graspseg

# Pass a CPU-only PyTorch wheel index as PIP_EXTRA_INDEX_URL to keep the multi-GB CUDA build out.
ARG PIP_EXTRA_INDEX_URL
COPY pyproject.toml README.md constraints.txt ./
COPY app ./app
COPY model ./model
COPY weights/graspseg_dgcnn.pt weights/graspseg_dgcnn.json ./weights/
RUN pip install --no-cache-dir -c constraints.txt . \
    && useradd --create-home --uid 10001 graspseg

USER 10001
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=60s --retries=3 \
    CMD ["python", "-c", "import urllib.request,sys; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=4).status == 200 else 1)"]
CMD ["python", "-m", "app"]
