"""Several replicas behind nginx: what clients see when one is drained and another killed.

    python bench/replicas.py                       # the full run: 3 replicas, 90 s of load
    python bench/replicas.py --seconds 20 --throughput-seconds 0

Starts three ``python -m app`` processes on loopback and nginx (Debian's package, run as its own
process with a generated config) in front of them, sends a steady load of `/segment` uploads from
several clients, sends SIGTERM to one replica a third of the way in (a drain: a rolling update
or a node drain) and SIGKILL to another at two thirds (a crash), and counts the requests that
did not get a 200, in each window. Then it measures throughput through nginx with one replica and
with three on the same machine.

nginx's open-source build checks upstreams passively (``max_fails`` / ``fail_timeout``: a
replica that refuses or drops a connection is skipped for a while); its ``proxy_next_upstream``
is set to ``error timeout http_502 http_503 non_idempotent`` so that a request whose replica
refused it, dropped it or was full (503) is sent to the next one. ``non_idempotent`` lets nginx
resend a POST: safe here, since ``/segment`` is a pure function of its upload. nginx buffers the
whole request body before it picks a replica, so a resend needs nothing from the client. What it
cannot retry is a request whose answer had begun to reach the client: with answers sent whole,
none in practice.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent))
import soak  # noqa: E402  (a sibling script: the same server helpers)

ROOT = Path(__file__).resolve().parent.parent
NGINX_CONF = """\
worker_processes 1;
daemon off;
pid {tmp}/nginx.pid;
error_log {tmp}/error.log warn;
{user}
events {{ worker_connections 256; }}
http {{
    access_log off;
    client_body_temp_path {tmp}/body;
    proxy_temp_path {tmp}/proxy;
    fastcgi_temp_path {tmp}/fastcgi;
    uwsgi_temp_path {tmp}/uwsgi;
    scgi_temp_path {tmp}/scgi;
    client_max_body_size 64m;
    upstream graspseg {{
{servers}
        keepalive 16;
    }}
    server {{
        listen 127.0.0.1:{port};
        location / {{
            proxy_pass http://graspseg;
            proxy_http_version 1.1;
            proxy_set_header Connection "";
            proxy_next_upstream error timeout http_502 http_503 non_idempotent;
            proxy_next_upstream_tries 3;
            proxy_connect_timeout 2s;
            proxy_read_timeout 60s;
        }}
    }}
}}
"""


def nginx_binary() -> str:
    """Debian's nginx (``apt-get install nginx-light``); None-safe callers skip without it."""
    for candidate in (shutil.which("nginx"), "/usr/sbin/nginx"):
        if candidate and Path(candidate).exists():
            return candidate
    raise FileNotFoundError("nginx is not installed: apt-get install nginx-light")


def start_nginx(upstream_ports: list[int], port: int, tmp: Path) -> subprocess.Popen:
    """nginx on 127.0.0.1:``port`` in front of the replicas, returned once it answers."""
    servers = "\n".join(f"        server 127.0.0.1:{p} max_fails=1 fail_timeout=10s;" for p in upstream_ports)
    user = "user root root;" if os.geteuid() == 0 else ""  # as root, workers would drop to nobody
    conf = tmp / "nginx.conf"
    conf.write_text(NGINX_CONF.format(tmp=tmp, servers=servers, port=port, user=user))
    proc = subprocess.Popen([nginx_binary(), "-c", str(conf), "-p", str(tmp)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    log = tmp / "error.log"
    return soak.wait_ready(proc, f"http://127.0.0.1:{port}/readyz", 20, "nginx", lambda: log.read_text() if log.exists() else "")


def load(base: str, seconds: float, concurrency: int, events: list[tuple[float, str, object]]) -> dict:
    """Clients POST the example mug for ``seconds``; each ``(at, name, action)`` event runs at its
    time. Every answer is counted in the window of the last event before it was sent."""
    upload = (ROOT / "examples" / "mug.ply").read_bytes()
    windows = ["before"] + [name for _, name, _ in events]
    counts = {w: {"requests": 0, "ok": 0, "failed": 0} for w in windows}
    failures: list[str] = []
    lock = threading.Lock()
    started = time.monotonic()
    stop_at = started + seconds
    current = {"window": "before"}

    def client() -> None:
        with httpx.Client(timeout=120) as http:
            while time.monotonic() < stop_at:
                window = current["window"]
                try:
                    r = http.post(f"{base}/segment", data={"class_id": "mug"}, files={"file": ("mug.ply", upload)})
                    ok, why = r.status_code == 200, f"{r.status_code} {r.text[:80]}"
                except httpx.HTTPError as exc:
                    ok, why = False, repr(exc)
                with lock:
                    counts[window]["requests"] += 1
                    counts[window]["ok" if ok else "failed"] += 1
                    if not ok:
                        failures.append(f"{window}: {why}")

    threads = [threading.Thread(target=client) for _ in range(concurrency)]
    for t in threads:
        t.start()
    for at, name, action in events:
        time.sleep(max(0.0, started + at - time.monotonic()))
        current["window"] = name
        action()
    for t in threads:
        t.join()
    elapsed = time.monotonic() - started
    total = sum(c["requests"] for c in counts.values())
    return {"windows": counts, "requests": total, "throughput_rps": round(total / elapsed, 2), "failures": failures[:10]}


def upstream_errors(log: Path) -> dict[str, int]:
    """What nginx logged about replicas it gave up on, by cause: each such request went to the
    next replica (or failed, if none was left)."""
    causes = {
        "refused": "Connection refused",
        "reset": "Connection reset by peer",
        "closed_early": "prematurely closed",
        "timed_out": "timed out",
        "marked_down": "no live upstreams",
    }
    text = log.read_text() if log.exists() else ""
    return {name: text.count(needle) for name, needle in causes.items()}


@contextlib.contextmanager
def cluster(weights: Path | None, count: int, threads: int):
    """``count`` replicas (``threads`` torch threads each) behind nginx; yields (base URL, the
    replicas' processes, nginx's error log) and stops them all afterwards."""
    tmp = Path(tempfile.mkdtemp(prefix="graspseg-nginx-"))
    ports = [soak.free_port() for _ in range(count)]
    front = soak.free_port()
    procs = []
    try:
        procs += [soak.start_server(weights, p, {"GRASPSEG_TORCH_THREADS": str(threads)}) for p in ports]
        replicas = list(procs)
        procs.append(start_nginx(ports, front, tmp))
        yield f"http://127.0.0.1:{front}", replicas, tmp / "error.log"
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(30)
                except subprocess.TimeoutExpired:
                    proc.kill()
        shutil.rmtree(tmp, ignore_errors=True)


def run(weights: Path | None, seconds: float, concurrency: int, throughput_seconds: float) -> dict:
    """Three replicas behind nginx (one torch thread each: they share the cores): a drain at a
    third of the run, a kill at two thirds; then, once they are gone, the throughput."""
    with cluster(weights, 3, 1) as (base, replicas, log):
        drained, killed = replicas[0], replicas[1]
        events = [(seconds / 3, "after_drain", lambda: drained.send_signal(signal.SIGTERM)), (2 * seconds / 3, "after_kill", killed.kill)]
        report = load(base, seconds, concurrency, events)
        report["drained_replica_exit"] = drained.wait(60)
        report["killed_replica_exit"] = killed.wait(10)
        report["replicas"] = 3
        report["nginx_upstream_errors"] = upstream_errors(log)
    if throughput_seconds > 0:
        report["throughput"] = throughput(weights, throughput_seconds, concurrency)
    return report


def throughput(weights: Path | None, seconds: float, concurrency: int) -> dict:
    """Requests per second through nginx with 1 replica (2 torch threads) and 3 (1 thread each)."""
    out = {}
    for count, threads in ((1, 2), (3, 1)):
        with cluster(weights, count, threads) as (base, _, _):
            load(base, 3, concurrency, [])  # warm-up
            result = load(base, seconds, concurrency, [])
        out[f"{count}_replica{'s' if count > 1 else ''}"] = {
            "throughput_rps": result["throughput_rps"],
            "failed": result["windows"]["before"]["failed"],
        }
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", type=Path)
    parser.add_argument("--seconds", type=float, default=90)
    parser.add_argument("--concurrency", type=int, default=6)
    parser.add_argument("--throughput-seconds", type=float, default=30)
    args = parser.parse_args(argv)
    report = run(args.weights, args.seconds, args.concurrency, args.throughput_seconds)
    print(json.dumps(report, indent=2))
    return 1 if report["windows"]["after_drain"]["failed"] or report["windows"]["before"]["failed"] else 0


if __name__ == "__main__":
    sys.exit(main())
