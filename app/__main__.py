"""``python -m app``: serve with uvicorn on the configured host and port."""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import signal

import uvicorn

from app.settings import Settings


def _drained(signum: int, frame: object) -> None:
    """Runs after uvicorn has drained: it re-raises the signal it caught, and a planned stop exits 0."""


M_ARENA_MAX = -8  # glibc's mallopt parameter number


def limit_malloc_arenas(arenas: int) -> bool:
    """Cap glibc's malloc arenas before any worker thread starts.

    Each request runs in a worker thread, and glibc gives threads arenas of their own that it
    rarely returns to the system: under a soak the server's RSS kept climbing (second-half
    growth 116 MB, 460 MB/min over 40 s at concurrency 8) and with two arenas it stayed flat
    (0.1 MB, 43 MB/min), `python bench/soak.py`. Returns False where there is no glibc.
    """
    if arenas <= 0:
        return False
    name = ctypes.util.find_library("c")
    try:
        return bool(ctypes.CDLL(name).mallopt(M_ARENA_MAX, arenas)) if name else False
    except (OSError, AttributeError):
        return False


def main() -> None:
    settings = Settings()
    if not limit_malloc_arenas(settings.malloc_arenas):
        logging.getLogger("graspseg").warning("could not cap malloc arenas: memory may grow under concurrent load")
    # uvicorn stops accepting on SIGTERM / SIGINT, finishes requests in flight (up to the
    # graceful timeout), then re-raises the signal to the handler that was there before it.
    signal.signal(signal.SIGTERM, _drained)
    signal.signal(signal.SIGINT, _drained)
    uvicorn.run("app.main:app", host=settings.host, port=settings.port, timeout_graceful_shutdown=30, log_level="info")


if __name__ == "__main__":
    main()
