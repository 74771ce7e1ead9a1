"""The real server in its own process: uploads cut off while they stream in, and SIGTERM draining."""

import re
import select
import signal
import socket
import threading
import time

import httpx
import pytest

from tests.conftest import EXAMPLES, soak

pytestmark = pytest.mark.slow  # real server processes


def _queued(base: str) -> float:
    """Requests holding or waiting for an inference slot, from the server's own metrics."""
    text = httpx.get(f"{base}/metrics", timeout=5).text
    return float(re.search(r"^graspseg_inference_queue (\S+)$", text, re.M).group(1))


def test_a_request_in_flight_at_sigterm_completes_and_new_connections_are_refused(random_weights):
    port = soak.free_port()
    proc = soak.start_server(random_weights, port)
    base = f"http://127.0.0.1:{port}"
    try:
        results = []
        files = {"file": ("mug.ply", (EXAMPLES / "mug.ply").read_bytes())}
        # six poses and six views: many forward passes, so the request is still running when the signal comes
        form = {"class_id": "mug", "orientation": "any", "views": "6"}

        def call() -> None:
            try:
                results.append(httpx.post(f"{base}/segment", data=form, files=files, timeout=120))
            except httpx.HTTPError as error:  # a dropped request shows in the assertions below
                results.append(error)

        worker = threading.Thread(target=call)
        worker.start()
        deadline = time.time() + 30
        while _queued(base) < 1:  # the server itself says the request holds the model
            assert time.time() < deadline, "the request never reached the model"
            time.sleep(0.02)
        proc.send_signal(signal.SIGTERM)
        time.sleep(0.5)
        assert worker.is_alive(), f"the request ended before the drain was checked: {results}"
        with pytest.raises(httpx.ConnectError):  # no new connection while the old request drains
            httpx.get(f"{base}/healthz", timeout=2)
        worker.join(120)
        assert [r.status_code for r in results] == [200]
        assert len(results[0].json()["labels"]) == 2048 and results[0].json()["views"] == 6
        assert proc.wait(timeout=60) == 0
    finally:
        if proc.poll() is None:
            proc.kill()


def test_an_upload_over_the_limit_is_refused_while_it_streams_in(random_weights):
    """A chunked body of 64 MiB against a 1 MiB limit: the 413 comes back after the server has read
    little more than the limit, long before the client has sent it all."""
    limit, chunk, total = 1 << 20, 64 << 10, 64 << 20
    port = soak.free_port()
    proc = soak.start_server(random_weights, port, {"GRASPSEG_MAX_UPLOAD_BYTES": str(limit)})
    sent, answer = 0, b""
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=30) as sock:
            boundary = "graspsegboundary"
            sock.sendall(
                (
                    f"POST /segment HTTP/1.1\r\nHost: 127.0.0.1\r\nTransfer-Encoding: chunked\r\n"
                    f"Content-Type: multipart/form-data; boundary={boundary}\r\n\r\n"
                ).encode()
            )
            head = f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="big.txt"\r\n\r\n'.encode()
            sock.sendall(b"%x\r\n%s\r\n" % (len(head), head))
            body = b"0 0 0\n" * (chunk // 6)
            while sent < total:
                if select.select([sock], [], [], 0)[0]:  # the server has answered
                    break
                try:
                    sock.sendall(b"%x\r\n%s\r\n" % (len(body), body))
                except (BrokenPipeError, ConnectionResetError):
                    break
                sent += len(body)
            sock.settimeout(10)
            try:
                while b"\r\n\r\n" not in answer:
                    data = sock.recv(65536)
                    if not data:
                        break
                    answer += data
            except ConnectionResetError:
                pass
        assert answer.startswith(b"HTTP/1.1 413"), answer[:200]
        assert b"payload_too_large" in answer or b"\r\n\r\n" in answer
        assert sent < 8 * limit, f"the client sent {sent} bytes before the answer: the body was not cut off"
        assert httpx.get(f"http://127.0.0.1:{port}/readyz", timeout=5).status_code == 200  # and the server is fine
    finally:
        proc.kill()
        proc.wait(timeout=30)
