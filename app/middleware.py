"""ASGI middleware: request metrics, and the upload size limit enforced while the body streams.

The limit is checked on every received chunk, so a 10 GB upload is cut off at the limit
instead of being buffered first; the client gets 413 and the route never sees the body.
"""

from __future__ import annotations

import json
import time

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.metrics import Metrics


async def _send_json(send: Send, status: int, body: bytes) -> None:
    await send(
        {
            "type": "http.response.start",
            "status": status,
            "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()), (b"connection", b"close")],
        }
    )
    await send({"type": "http.response.body", "body": body})


class BodyLimit:
    def __init__(self, app: ASGIApp, max_bytes: int, on_reject) -> None:
        self.app, self.max_bytes, self.on_reject = app, max_bytes, on_reject

    def _body(self) -> bytes:
        detail = f"the upload is over the limit of {self.max_bytes} bytes: send fewer points or a binary format (PLY or NPY)"
        return json.dumps({"error": "payload_too_large", "detail": detail}).encode()

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers") or [])
        declared = headers.get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.max_bytes:
            self.on_reject()
            await _send_json(send, 413, self._body())
            return
        received = 0
        rejected = False

        async def limited_receive() -> Message:
            nonlocal received, rejected
            if rejected:
                return {"type": "http.disconnect"}
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    rejected = True
                    self.on_reject()
                    await _send_json(send, 413, self._body())
                    return {"type": "http.disconnect"}
            return message

        async def guarded_send(message: Message) -> None:
            if not rejected:
                await send(message)

        await self.app(scope, limited_receive, guarded_send)


class RequestMetrics:
    def __init__(self, app: ASGIApp, metrics: Metrics) -> None:
        self.app, self.metrics = app, metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        route = scope.get("path", "")
        if route.startswith("/static/"):
            route = "/static"
        elif route.startswith("/v2"):  # the model name is the client's: keep the label set bounded
            route = route if route in ("/v2/models/graspseg/infer", "/v2/health/live", "/v2/health/ready") else "/v2 other"
        elif route not in ("/segment", "/healthz", "/readyz", "/model", "/classes", "/metrics", "/openapi.json", "/docs", "/", "/viewer"):
            route = "other"
        status = {"code": 500}

        async def recording_send(message: Message) -> None:
            if message["type"] == "http.response.start":
                status["code"] = message["status"]
            await send(message)

        started = time.perf_counter()
        self.metrics.in_flight.inc()
        try:
            await self.app(scope, receive, recording_send)
        finally:
            self.metrics.in_flight.dec()
            self.metrics.latency.labels(route).observe(time.perf_counter() - started)
            self.metrics.requests.labels(route, str(status["code"])).inc()
