"""The real server in its own process: SIGTERM finishes the request in flight and exits 0."""

import signal
import threading
import time

import httpx
import pytest

from tests.conftest import EXAMPLES, soak

pytestmark = pytest.mark.slow  # real server processes


def test_sigterm_drains_in_flight_requests_and_exits_zero(random_weights):
    port = soak.free_port()
    proc = soak.start_server(random_weights, port)
    base = f"http://127.0.0.1:{port}"
    try:
        data = (EXAMPLES / "mug.ply").read_bytes()
        results = []

        def call():
            files = {"file": ("mug.ply", data)}
            results.append(httpx.post(f"{base}/segment", data={"class_id": "mug"}, files=files, timeout=60))

        workers = [threading.Thread(target=call) for _ in range(3)]
        for w in workers:
            w.start()
        time.sleep(0.3)  # the requests are in flight
        proc.send_signal(signal.SIGTERM)
        for w in workers:
            w.join(60)
        assert proc.wait(timeout=60) == 0
        assert [r.status_code for r in results] == [200, 200, 200]
        assert all(len(r.json()["labels"]) == 2048 for r in results)
    finally:
        if proc.poll() is None:
            proc.kill()
