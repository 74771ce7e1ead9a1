"""``python -m app``: serve with uvicorn on the configured host and port."""

from __future__ import annotations

import uvicorn

from app.settings import Settings


def main() -> None:
    settings = Settings()
    uvicorn.run("app.main:app", host=settings.host, port=settings.port, timeout_graceful_shutdown=30, log_level="info")


if __name__ == "__main__":
    main()
