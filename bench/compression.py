"""What gzip saves and costs on /segment answers of 2,048 and 200,000 points.

    python bench/compression.py

Starts the service with the shipped weights on loopback and sends the example mug as it is
(2,048 points) and resampled to 200,000 points with 0.5 mm of noise, once asking for gzip and
once not. Prints the answer's bytes on the wire and the client's wall time for each, then how
long gzip itself takes on the real answer at levels 1, 6 and 9 (the service uses
``app.main.GZIP_LEVEL``).
"""

from __future__ import annotations

import gzip
import io
import json
import statistics
import sys
import time
from pathlib import Path

import httpx
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import soak  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def clouds() -> dict[int, bytes]:
    from model.io.pointcloud import read_point_cloud

    mug = read_point_cloud((ROOT / "examples" / "mug.ply").read_bytes(), "mug.ply").points
    rng = np.random.default_rng(0)
    out = {}
    for n in (len(mug), 200_000):
        cloud = mug if n == len(mug) else mug[rng.integers(0, len(mug), n)] + rng.normal(0, 5e-4, (n, 3)).astype(np.float32)
        buf = io.BytesIO()
        np.save(buf, cloud.astype(np.float32))
        out[n] = buf.getvalue()
    return out


def main() -> int:
    port = soak.free_port()
    server = soak.start_server(None, port)
    base = f"http://127.0.0.1:{port}/segment"
    report = {}
    try:
        for n, data in clouds().items():
            row = {}
            for encoding in ("identity", "gzip"):
                times, wire = [], 0
                for _ in range(4):
                    started = time.perf_counter()
                    with httpx.stream(
                        "POST",
                        base,
                        data={"class_id": "mug"},
                        files={"file": ("c.npy", data)},
                        headers={"Accept-Encoding": encoding},
                        timeout=300,
                    ) as r:
                        raw = b"".join(r.iter_raw())
                    times.append(1000 * (time.perf_counter() - started))
                    wire = len(raw)
                row[encoding] = {"bytes": wire, "client_ms": round(statistics.median(times[1:]), 1)}
            body = httpx.post(
                base, data={"class_id": "mug"}, files={"file": ("c.npy", data)}, headers={"Accept-Encoding": "identity"}, timeout=300
            )
            levels = {}
            for level in (1, 6, 9):
                started = time.perf_counter()
                size = len(gzip.compress(body.content, level))
                levels[level] = {"bytes": size, "ms": round(1000 * (time.perf_counter() - started), 1)}
            row["gzip_levels"] = levels
            report[n] = row
    finally:
        server.terminate()
        server.wait(30)
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
