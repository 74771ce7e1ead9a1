"""The ASGI app: ``app.main:app``. A factory so tests can build one per settings."""

from __future__ import annotations

import logging
from contextlib import asynccontextmanager

import anyio
import numpy as np
import torch
from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles
from starlette.middleware.gzip import GZipMiddleware

from app.errors import install_handlers
from app.middleware import BodyLimit, RequestMetrics
from app.oip import router as oip_router
from app.routes import STATIC, router
from app.settings import Settings
from app.state import ServiceState
from model.batching import MicroBatcher
from model.inference import Segmenter
from model.threads import SharedCores

log = logging.getLogger("graspseg")
VERSION = "1.0.0"
WARMUP_RUNS = 3
# Answers over 4 KB go gzip-compressed to clients that accept it. Level 1, not Starlette's 9: on a
# 200,000-point answer level 9 took seconds for a few percent less (python bench/compression.py).
GZIP_MIN_BYTES = 4096
GZIP_LEVEL = 1


def load_model(state: ServiceState) -> None:
    """Load and verify the weights, then warm up before reporting ready."""
    settings = state.settings
    if settings.batch_max > 1:
        forward = lambda network: MicroBatcher(network, settings.batch_max, settings.batch_wait_ms)  # noqa: E731
        log.info("micro-batching on: up to %d clouds, %.1f ms wait", settings.batch_max, settings.batch_wait_ms)
    else:
        # Each forward sets its own worker thread's intra-op threads: all the cores when it runs
        # alone, an equal share when others run beside it, whatever that thread ran before.
        forward = lambda network: SharedCores(network, max(1, settings.torch_threads))  # noqa: E731
    segmenter = Segmenter.from_file(settings.weights, forward=forward, max_fills=settings.max_fills)
    rng = np.random.default_rng(0)
    warm = rng.normal(size=(segmenter.points, 3)).astype(np.float32)
    for _ in range(WARMUP_RUNS):  # TorchScript's profiling executor optimises over the first calls
        segmenter.segment(warm, 0)
    state.segmenter = segmenter
    state.ready = True
    log.info("model %s %s ready (sha256 %s)", segmenter.card.name, segmenter.card.version, segmenter.card.sha256)


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()
    state = ServiceState(settings=settings)

    @asynccontextmanager
    async def lifespan(_: FastAPI):
        torch.set_num_threads(max(1, settings.torch_threads))
        state.limiter = anyio.CapacityLimiter(max(1, settings.max_concurrency))
        # A missing or tampered weights file raises here and stops start-up with its message.
        await anyio.to_thread.run_sync(load_model, state)
        yield
        state.ready = False
        if state.segmenter is not None and isinstance(state.segmenter.forward, MicroBatcher):
            state.segmenter.forward.close()

    app = FastAPI(
        title="graspseg",
        version=VERSION,
        description="Where to grasp a household object: per-point graspable labels from an enhanced DGCNN.",
        lifespan=lifespan,
    )
    app.state.service = state
    install_handlers(app, lambda code: state.metrics.errors.labels(code).inc())
    app.include_router(router)
    app.include_router(oip_router)
    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    app.add_middleware(
        BodyLimit, max_bytes=settings.max_upload_bytes, on_reject=lambda: state.metrics.errors.labels("payload_too_large").inc()
    )
    app.add_middleware(GZipMiddleware, minimum_size=GZIP_MIN_BYTES, compresslevel=GZIP_LEVEL)
    app.add_middleware(RequestMetrics, metrics=state.metrics)
    return app


app = create_app()
