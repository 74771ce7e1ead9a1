"""``python -m app``: serve with uvicorn on the configured host and port."""

from __future__ import annotations

import logging
import signal

import uvicorn

from app.settings import Settings
from model.allocator import keep_freed_memory, limit_malloc_arenas


def _drained(signum: int, frame: object) -> None:
    """Runs after uvicorn has drained: it re-raises the signal it caught, and a planned stop exits 0."""


def main() -> None:
    settings = Settings()
    keep_freed_memory(False)  # a server that keeps its peak heap fragments it: see model/allocator.py
    if not limit_malloc_arenas(settings.malloc_arenas):
        logging.getLogger("graspseg").warning("could not cap malloc arenas: memory may grow under concurrent load")
    # uvicorn stops accepting on SIGTERM / SIGINT, finishes requests in flight (up to the
    # graceful timeout), then re-raises the signal to the handler that was there before it.
    signal.signal(signal.SIGTERM, _drained)
    signal.signal(signal.SIGINT, _drained)
    uvicorn.run("app.main:app", host=settings.host, port=settings.port, timeout_graceful_shutdown=30, log_level="info")


if __name__ == "__main__":
    main()
