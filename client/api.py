"""``GraspsegClient``: the multipart POST, retries on 503 and the answer's errors, written once."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import httpx

DEFAULT_URL = "http://127.0.0.1:8000"
MAX_RETRY_WAIT_S = 30.0


class GraspsegError(RuntimeError):
    """An error answer of the service: its HTTP status, stable code and what to fix."""

    def __init__(self, status: int, code: str, detail: str) -> None:
        super().__init__(f"{status} {code}: {detail}")
        self.status, self.code, self.detail = status, code, detail


class GraspsegClient:
    """One service endpoint. ``retries``: how many times a 503 (loading, or the queue full) or a
    refused connection is retried, waiting the server's ``Retry-After`` (at most 30 s) or a
    doubling back-off."""

    def __init__(self, url: str = DEFAULT_URL, api_key: str | None = None, timeout: float = 120.0, retries: int = 3) -> None:
        self.url = url.rstrip("/")
        self.retries = retries
        headers = {"X-API-Key": api_key} if api_key else {}
        self._http = httpx.Client(base_url=self.url, headers=headers, timeout=timeout)

    def __enter__(self) -> GraspsegClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._http.close()

    def _request(self, method: str, path: str, **kwargs: Any) -> httpx.Response:
        wait = 0.5
        for attempt in range(self.retries + 1):
            try:
                response = self._http.request(method, path, **kwargs)
            except httpx.TransportError as exc:
                if attempt == self.retries:
                    raise GraspsegError(0, "unreachable", f"{self.url} did not answer ({exc}); is the service running?") from None
            else:
                if response.status_code != 503 or attempt == self.retries:
                    break
                wait = float(response.headers.get("retry-after", wait))
            time.sleep(min(wait, MAX_RETRY_WAIT_S))
            wait *= 2
        if response.status_code >= 400:
            try:
                body = response.json()
                code, detail = body.get("error", "error"), body.get("detail", body.get("error", response.text))
            except ValueError:
                code, detail = "error", response.text[:200]
            raise GraspsegError(response.status_code, str(code), str(detail))
        return response

    def ready(self) -> bool:
        """True once the model is loaded (``/readyz``), without retrying."""
        try:
            return self._http.get("/readyz").status_code == 200
        except httpx.TransportError:
            return False

    def classes(self) -> list[dict]:
        return self._request("GET", "/classes").json()

    def model(self) -> dict:
        return self._request("GET", "/model").json()

    def _form(
        self,
        file: Path | bytes,
        class_id: int | str,
        labels: Path | bytes | None,
        orientation: str,
        views: int | None,
        filename: str | None,
    ) -> dict:
        def part(value: Path | bytes, name: str | None) -> tuple[str, bytes]:
            if isinstance(value, bytes | bytearray):
                return (name or "upload", bytes(value))
            return (Path(value).name, Path(value).read_bytes())

        files = {"file": part(file, filename)}
        if labels is not None:
            files["labels"] = part(labels, "labels")
        data = {"class_id": str(class_id), "orientation": orientation}
        if views is not None:
            data["views"] = str(views)
        return {"files": files, "data": data}

    def segment(
        self,
        file: Path | bytes,
        class_id: int | str,
        labels: Path | bytes | None = None,
        orientation: str = "up",
        views: int | None = None,
        filename: str | None = None,
    ) -> dict:
        """The JSON answer for one cloud: ``labels`` per point, ``graspable_probability``,
        ``grasp_regions``, ``iou`` (with labels), ``timings_ms``, ``model``, ``warnings``."""
        return self._request("POST", "/segment", **self._form(file, class_id, labels, orientation, views, filename)).json()

    def segment_ply(
        self, file: Path | bytes, class_id: int | str, orientation: str = "up", views: int | None = None, filename: str | None = None
    ) -> bytes:
        """The answer as a binary PLY: the received points with ``label``, ``region`` and colours."""
        form = self._form(file, class_id, None, orientation, views, filename)
        return self._request("POST", "/segment", params={"format": "ply"}, **form).content
