"""What keeping freed memory (model/allocator.py) buys: training steps and a served request, timed
with glibc's own behaviour and with the thresholds the project sets.

    python bench/allocator.py [--steps 4] [--batch 8] [--points 2048]

Each setting runs in a fresh process (the thresholds are process-wide and apply from the first
allocation), with random clouds and neighbours, since only the sizes matter. Prints the median
step time after the first (which warms up), the process's minor page faults, and the median time
of one request through ``Segmenter`` with the shipped weights. Run it on a quiet machine.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CHILD = r"""
import json, resource, statistics, sys, time
import numpy as np, torch
from model.allocator import keep_freed_memory
kept = keep_freed_memory(True)
from model.network.dgcnn import DGCNNPartSeg
from model.inference import Segmenter
from model.classes import resolve_class
from model.weights import DEFAULT_WEIGHTS
steps, batch, points = map(int, sys.argv[1:4])
torch.set_num_threads(2)
torch.manual_seed(0)
net = DGCNNPartSeg().train()
opt = torch.optim.Adam(net.parameters(), 1e-4)
x, c = torch.randn(batch, 3, points), torch.randint(0, 6, (batch,))
idx, y = torch.randint(0, points, (batch, points, 20)), torch.randint(0, 12, (batch, points))
times = []
for _ in range(steps):
    t0 = time.perf_counter()
    loss = torch.nn.functional.cross_entropy(net(x, c, idx).reshape(-1, 12), y.reshape(-1))
    opt.zero_grad(); loss.backward(); opt.step()
    times.append(time.perf_counter() - t0)
faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
seg = Segmenter.from_file(DEFAULT_WEIGHTS)
cloud = np.random.default_rng(0).normal(size=(points, 3)).astype(np.float32)
served = []
for _ in range(6):
    t0 = time.perf_counter(); seg.segment(cloud, resolve_class("mug").id); served.append(time.perf_counter() - t0)
print(json.dumps({"kept": kept, "step_s": statistics.median(times[1:]), "minor_faults": faults,
                  "request_ms": 1000 * statistics.median(served[1:])}))
"""


def run(keep: bool, steps: int, batch: int, points: int) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("MALLOC_")}
    env["GRASPSEG_KEEP_FREED_MEMORY"] = "1" if keep else "0"
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(steps), str(batch), str(points)], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=4)
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--points", type=int, default=2048)
    args = parser.parse_args(argv)
    print(f"training step at batch {args.batch}, {args.points} points, median of {args.steps - 1} after the first")
    print("one request through Segmenter with the shipped weights, median of 5 after the first")
    print("| glibc thresholds | step (s) | minor page faults | request (ms) |")
    print("|---|---|---|---|")
    for keep in (False, True):
        r = run(keep, args.steps, args.batch, args.points)
        label = "the project's (model/allocator.py)" if r["kept"] else "glibc's defaults"
        print(f"| {label} | {r['step_s']:.2f} | {r['minor_faults']:,} | {r['request_ms']:.1f} |")


if __name__ == "__main__":
    main()
