"""The real server in its own process: SIGTERM finishes the request in flight and exits 0."""

import os
import signal
import socket
import subprocess
import sys
import threading
import time

import httpx

from tests.conftest import EXAMPLES, ROOT


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_sigterm_drains_in_flight_requests_and_exits_zero(random_weights):
    port = _free_port()
    env = {**os.environ, "GRASPSEG_WEIGHTS": str(random_weights), "GRASPSEG_PORT": str(port), "GRASPSEG_TORCH_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "app"], cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.time() + 90
        while time.time() < deadline:
            try:
                if httpx.get(f"{base}/readyz", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            time.sleep(0.3)
        else:
            raise AssertionError("server never became ready")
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
