"""Load and soak: concurrent clients mix good and bad uploads against a real server on loopback.

    python bench/soak.py --seconds 180 --concurrency 16        # starts its own server
    python bench/soak.py --url http://127.0.0.1:8000 --seconds 60
    python bench/soak.py --mixed --seconds 1800 --concurrency 8  # 400 to 50,000 points, a fifth bad

Checks: no crash, no 5xx, every good answer identical to the same input's answer at rest
(determinism under concurrency), every bad upload its documented 4xx, and the server's memory
flat across the run: RSS sampled twice a second, reported as first, last, peak, growth over
the second half and a fitted slope in MB per minute. Bounded in time and count; loopback only.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def uploads() -> tuple[dict[str, tuple[bytes, str]], dict[str, tuple[bytes, str, int]]]:
    """Good files (data, class) and bad files (data, class, expected status)."""
    ex = ROOT / "examples"
    rng = np.random.default_rng(0)
    cloud = rng.normal(size=(3000, 3)).astype(np.float32) * 0.05
    buf = io.BytesIO()
    np.save(buf, cloud)
    good = {
        "mug.ply": ((ex / "mug.ply").read_bytes(), "mug"),
        "knife.npy": ((ex / "knife.npy").read_bytes(), "knife"),
        "blob.npy": (buf.getvalue(), "bottle"),
    }
    bad = {
        "random": (bytes(rng.integers(128, 256, 2048, dtype=np.uint8)), "mug", 415),
        "truncated": ((ex / "mug.ply").read_bytes()[:-100], "mug", 400),
        "class": ((ex / "mug.ply").read_bytes(), "cup", 422),
        "nan": (b"nan nan nan\n" * 100, "mug", 422),
    }
    return good, bad


# (points, class sent): uploads under the network's 2,048 points are filled up the card's number
# of times for their class (3 for bottles, 4 for eyeglasses and mugs in 1.8.1), so the small
# ones are sent as those classes to mix batches of every size the service runs
MIXED_SIZES = ((400, "mug"), (700, "bottle"), (1000, "eyeglasses"), (2048, "mug"), (5000, "mug"), (20000, "mug"), (50000, "mug"))
MIXED_BAD_SHARE = 0.2


def mixed_uploads() -> dict[str, tuple[bytes, str]]:
    """Clouds of the sizes robots send, from 400 to 50,000 points: the example mug, drawn with
    0.5 mm of noise per copy, as ``.npy`` (the sizes, and the fills of the small ones, are what
    stress the allocator)."""
    from model.io.pointcloud import read_point_cloud

    mug = read_point_cloud((ROOT / "examples" / "mug.ply").read_bytes(), "mug.ply").points
    rng = np.random.default_rng(1)
    good = {}
    for size, class_name in MIXED_SIZES:
        cloud = mug[rng.integers(0, len(mug), size)] + rng.normal(0, 5e-4, (size, 3)).astype(np.float32)
        buf = io.BytesIO()
        np.save(buf, cloud.astype(np.float32))
        good[f"{class_name}_{size}.npy"] = (buf.getvalue(), class_name)
    return good


def rss_kb(pid: int, field: str = "VmRSS") -> int:
    """A memory figure of a process from /proc in kB: VmRSS (now) or VmHWM (peak)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(f"{field}:"):
            return int(line.split()[1])
    return -1


def _post(client: httpx.Client, base: str, data: bytes, class_id: str) -> httpx.Response:
    return client.post(f"{base}/segment", data={"class_id": class_id}, files={"file": ("upload", data)}, timeout=120)


def rss_trend(samples: list[tuple[float, float]]) -> dict:
    """First, last and peak RSS, the growth over the second half of the run, and the slope of a
    least-squares line through all samples (MB per minute): memory that only warms up flattens
    out in the second half, a leak keeps its slope."""
    if len(samples) < 4:
        return {
            "rss_first_mb": None,
            "rss_last_mb": None,
            "rss_peak_mb": None,
            "rss_second_half_growth_mb": None,
            "rss_slope_mb_per_min": None,
            "rss_samples": len(samples),
        }
    t = np.array([s[0] for s in samples])
    mb = np.array([s[1] for s in samples])
    half = len(mb) // 2
    return {
        "rss_first_mb": round(float(mb[0]), 1),
        "rss_last_mb": round(float(mb[-1]), 1),
        "rss_peak_mb": round(float(mb.max()), 1),
        "rss_second_half_growth_mb": round(float(mb[-1] - mb[half]), 1),
        "rss_slope_mb_per_min": round(float(np.polyfit(t, mb, 1)[0] * 60), 1),
        "rss_samples": len(mb),
    }


def run_soak(
    base: str,
    seconds: float,
    concurrency: int,
    max_requests: int,
    server_pid: int | None = None,
    warmup_seconds: float = 5.0,
    mixed: bool = False,
) -> dict:
    """Warm up at full concurrency (thread pools and allocator caches fill), then measure.

    ``mixed``: the good uploads are clouds of 400 to 50,000 points and a fifth of all requests
    are bad files; otherwise the examples and a blob, with bad files as often as each good one."""
    good, bad = uploads()
    bad_share = None
    if mixed:
        good, bad_share = mixed_uploads(), MIXED_BAD_SHARE
    with httpx.Client() as client:
        reference = {name: _post(client, base, data, cls).json()["labels"] for name, (data, cls) in good.items()}
    _phase(base, warmup_seconds, concurrency, max_requests, good, bad, reference, bad_share)
    samples: list[tuple[float, float]] = []
    done = threading.Event()

    def sample_rss() -> None:  # the memory trend, not just two end points
        t0 = time.monotonic()
        while server_pid and not done.is_set():
            samples.append((time.monotonic() - t0, rss_kb(server_pid) / 1024))
            done.wait(0.5)

    sampler = threading.Thread(target=sample_rss, daemon=True)
    sampler.start()
    report = _phase(base, seconds, concurrency, max_requests, good, bad, reference, bad_share)
    done.set()
    sampler.join()
    report.update(rss_trend(samples))
    report["warmup_seconds"] = warmup_seconds
    report["uploads"] = "mixed" if mixed else "examples"
    return report


def _phase(
    base: str, seconds: float, concurrency: int, max_requests: int, good: dict, bad: dict, reference: dict, bad_share: float | None
) -> dict:
    counts = {"requests": 0, "good": 0, "bad": 0, "mismatched": 0, "unexpected_status": 0, "server_errors": 0}
    problems: list[str] = []
    lock = threading.Lock()
    stop_at = time.monotonic() + seconds
    names = [("good", n) for n in good] + [("bad", n) for n in bad]

    def worker(seed: int) -> None:
        rng = np.random.default_rng(seed)
        with httpx.Client() as client:
            while time.monotonic() < stop_at:
                with lock:
                    if counts["requests"] >= max_requests:
                        return
                    counts["requests"] += 1
                if bad_share is None:
                    kind, name = names[int(rng.integers(len(names)))]
                elif rng.random() < bad_share:
                    kind, name = "bad", list(bad)[int(rng.integers(len(bad)))]
                else:
                    kind, name = "good", list(good)[int(rng.integers(len(good)))]
                if kind == "good":
                    data, cls = good[name]
                    r = _post(client, base, data, cls)
                    ok = r.status_code == 200 and r.json()["labels"] == reference[name]
                    with lock:
                        counts["good"] += 1
                        if r.status_code != 200:
                            counts["unexpected_status"] += 1
                            problems.append(f"{name}: {r.status_code} {r.text[:120]}")
                        elif not ok:
                            counts["mismatched"] += 1
                else:
                    data, cls, expected = bad[name]
                    r = _post(client, base, data, cls)
                    with lock:
                        counts["bad"] += 1
                        if r.status_code != expected:
                            counts["unexpected_status"] += 1
                            problems.append(f"{name}: {r.status_code}, expected {expected}")
                if r.status_code >= 500:
                    with lock:
                        counts["server_errors"] += 1

    threads = [threading.Thread(target=worker, args=(i,)) for i in range(concurrency)]
    started = time.monotonic()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    elapsed = time.monotonic() - started
    return {
        **counts,
        "seconds": round(elapsed, 1),
        "concurrency": concurrency,
        "throughput_rps": round(counts["requests"] / max(elapsed, 1e-9), 2),
        "problems": problems[:10],
    }


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(weights: Path | None, port: int, settings: dict[str, str] | None = None) -> subprocess.Popen:
    """``python -m app`` on loopback, returned once /readyz answers 200; ``settings`` are extra env vars."""
    env = {**os.environ, "GRASPSEG_PORT": str(port), **(settings or {})}
    if weights:
        env["GRASPSEG_WEIGHTS"] = str(weights)
    proc = subprocess.Popen([sys.executable, "-m", "app"], cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return wait_ready(proc, f"http://127.0.0.1:{port}/readyz", 120, "the server")


def wait_ready(proc: subprocess.Popen, url: str, seconds: float, what: str, why_exited=lambda: "") -> subprocess.Popen:
    """``proc`` once ``url`` answers 200; killed, with an error, if it exits or ``seconds`` pass."""
    deadline = time.time() + seconds
    while time.time() < deadline:
        try:
            if httpx.get(url, timeout=1).status_code == 200:
                return proc
        except httpx.HTTPError:
            pass
        if proc.poll() is not None:
            raise RuntimeError(f"{what} exited during start-up {why_exited()}".strip())
        time.sleep(0.3)
    proc.kill()
    raise RuntimeError(f"{what} never became ready")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", help="an already running server on loopback; otherwise one is started")
    parser.add_argument("--weights", type=Path)
    parser.add_argument("--seconds", type=float, default=180)
    parser.add_argument("--concurrency", type=int, default=16)
    parser.add_argument("--max-requests", type=int, default=100_000)
    parser.add_argument("--mixed", action="store_true", help="clouds of 400 to 50,000 points, a fifth of requests bad files")
    parser.add_argument("--env", action="append", default=[], metavar="NAME=VALUE", help="a setting for the server it starts")
    args = parser.parse_args(argv)
    proc = None
    if args.url:
        base, pid = args.url.rstrip("/"), None
    else:
        port = free_port()
        proc = start_server(args.weights, port, dict(item.split("=", 1) for item in args.env))
        base, pid = f"http://127.0.0.1:{port}", proc.pid
    try:
        report = run_soak(base, args.seconds, args.concurrency, args.max_requests, pid, mixed=args.mixed)
    finally:
        if proc is not None:
            proc.terminate()
            proc.wait(60)
    print(json.dumps(report, indent=2))
    failed = report["server_errors"] or report["mismatched"] or report["unexpected_status"]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
