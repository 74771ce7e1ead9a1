"""Typed API errors and the handlers that turn every failure into ``{"error", "detail"}`` JSON."""

from __future__ import annotations

import logging

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from model.io.errors import PointCloudError

log = logging.getLogger("graspseg")

READER_STATUS = {
    "unsupported_format": (415, "unsupported_format"),
    "malformed": (400, "unreadable_file"),
    "invalid_points": (422, "invalid_points"),
    "too_many_points": (413, "too_many_points"),
    "invalid_labels": (422, "invalid_labels"),
}


class ApiError(Exception):
    """An error with its HTTP status, a stable code for clients, and a fix-it message."""

    def __init__(self, status: int, code: str, detail: str, headers: dict[str, str] | None = None) -> None:
        super().__init__(detail)
        self.status, self.code, self.detail, self.headers = status, code, detail, headers or {}

    @classmethod
    def from_reader(cls, exc: PointCloudError, what: str = "file") -> ApiError:
        status, code = READER_STATUS[exc.kind]
        return cls(status, code, f"{what}: {exc.message}")


def error_response(status: int, code: str, detail: str, headers: dict[str, str] | None = None) -> JSONResponse:
    return JSONResponse({"error": code, "detail": detail}, status_code=status, headers=headers)


def install_handlers(app: FastAPI, on_error) -> None:
    """``on_error(code)`` is called for every error answered, for the metrics."""

    @app.exception_handler(ApiError)
    async def _api(_: Request, exc: ApiError) -> JSONResponse:
        on_error(exc.code)
        return error_response(exc.status, exc.code, exc.detail, exc.headers)

    @app.exception_handler(RequestValidationError)
    async def _validation(_: Request, exc: RequestValidationError) -> JSONResponse:
        parts = []
        for err in exc.errors():
            where = ".".join(str(x) for x in err.get("loc", ()) if x != "body")
            parts.append(f"{where}: {err.get('msg')}")
        on_error("invalid_request")
        return error_response(422, "invalid_request", "; ".join(parts) or "invalid request")

    @app.exception_handler(StarletteHTTPException)
    async def _http(_: Request, exc: StarletteHTTPException) -> JSONResponse:
        code = {404: "not_found", 405: "method_not_allowed"}.get(exc.status_code, "http_error")
        on_error(code)
        return error_response(exc.status_code, code, str(exc.detail))

    @app.exception_handler(Exception)
    async def _unexpected(_: Request, exc: Exception) -> JSONResponse:
        log.exception("unexpected error")
        on_error("internal_error")
        return error_response(500, "internal_error", "the server failed on this request; it has been logged")
