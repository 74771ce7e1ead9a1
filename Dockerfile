# CPU-only image of the graspseg service with the shipped weights baked in.
# Build: `make image` (scripts/image.sh: builds, runs and checks it), or any OCI builder.
# Keep the multi-GB CUDA build of torch out: pass the CPU wheel index as PIP_EXTRA_INDEX_URL
# (https://download.pytorch.org/whl/cpu), or a folder holding the CPU wheel as PIP_FIND_LINKS.
FROM docker.io/library/debian:bookworm-slim AS build
# bookworm's python3 is 3.11 for the release's whole life; a version pin would break at each point release
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends python3 python3-venv \
    && rm -rf /var/lib/apt/lists/*
ARG PIP_EXTRA_INDEX_URL
ARG PIP_FIND_LINKS
ARG PIP_CERT
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /src
COPY pyproject.toml README.md constraints.txt ./
COPY app ./app
COPY model ./model
# pip compiles the bytecode as it installs, so a read-only root file system costs nothing at start.
# torch's C++ headers (for building extensions), its own test suite and test binaries are not
# needed to serve: 0.2 GB less.
RUN python3 -m venv /opt/venv \
    && /opt/venv/bin/pip install -c constraints.txt . \
    && rm -rf /opt/venv/lib/python3.11/site-packages/torch/include /opt/venv/lib/python3.11/site-packages/torch/test \
    && find /opt/venv/lib/python3.11/site-packages/torch/bin -name 'test_*' -delete

FROM docker.io/library/debian:bookworm-slim
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends python3 \
    && apt-get clean \
    && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin \
    && useradd --create-home --uid 10001 graspseg
COPY --from=build /opt/venv /opt/venv
COPY weights/graspseg_dgcnn.pt weights/graspseg_dgcnn.json /srv/graspseg/weights/
ENV PATH=/opt/venv/bin:$PATH \
    PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    NUMBA_CACHE_DIR=/tmp/numba-cache \
    GRASPSEG_HOST=0.0.0.0 \
    GRASPSEG_PORT=8000 \
    GRASPSEG_WEIGHTS=/srv/graspseg/weights/graspseg_dgcnn.pt
WORKDIR /srv/graspseg
USER 10001
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=60s --retries=3 \
    CMD ["python", "-c", "import os, sys, urllib.request; port = os.environ.get('GRASPSEG_PORT', '8000'); sys.exit(0 if urllib.request.urlopen(f'http://127.0.0.1:{port}/healthz', timeout=4).status == 200 else 1)"]
CMD ["python", "-m", "app"]
