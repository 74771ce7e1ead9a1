"""How many of a request's frames should one forward pass take? All at once, or one at a time.

    python bench/passes.py [--weights weights/graspseg_dgcnn.pt] [--repeats 7] [--out docs/passes.md]

A request can run several frames of 2,048 points through the network: the fills of a small
upload (``model.geometry.resample.Fills``), test-time views, and the six up candidates of
``orientation=any``. Each cell is measured in a process of its own, so that the peak resident
memory (``ru_maxrss``, after loading the weights and warming up) is that cell's alone: first the
network's forward on F frames in one pass against F passes of one frame, then whole requests
(``Segmenter.segment``) with ``frames_per_pass`` at its served value (``FRAMES_PER_PASS``) and at
the request's frame count. Medians over ``--repeats`` runs after three warm-up runs, two threads.
"""

from __future__ import annotations

import model as _package  # noqa: F401  (first, before torch, as in the service: OpenMP's wait policy)

# isort: split
import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parent.parent
FRAMES = (1, 2, 4, 6)
# (label, points sent, class, orientation, fills, frames the request runs with the 1.8.1 card)
REQUESTS = (
    ("400-point mug, one fill (`GRASPSEG_MAX_FILLS=1`)", 400, "mug", "up", 1, 1),
    ("400-point mug, the card's 4 fills", 400, "mug", "up", 4, 4),
    ("2,048-point bottle, `orientation=any`", 2048, "bottle", "any", 1, 6),
)


def measure(cell: dict, weights: Path, repeats: int) -> dict:
    """One cell, in this process: median ms and peak RSS in MiB."""
    from model.classes import resolve_class
    from model.inference import Segmenter, graspable_probability

    torch.set_num_threads(2)
    rng = np.random.default_rng(0)
    per_pass = cell["frames"] if cell["per_pass"] == "all" else 1
    if cell["kind"] == "forward":
        segmenter = Segmenter.from_file(weights)
        cloud = rng.normal(size=(segmenter.points, 3)).astype(np.float32)
        frames = np.repeat(cloud[None], cell["frames"], axis=0)
        neighbours = segmenter._neighbourhood(cloud).indices[None]

        def run() -> None:
            with torch.inference_mode():
                graspable_probability(segmenter.forward, frames, np.array([0]), neighbours, per_pass)
    else:
        from model.card import ModelCard
        from model.weights import load_torchscript

        network, card = load_torchscript(weights)
        segmenter = Segmenter(network, ModelCard.parse(card), frames_per_pass=per_pass)
        cloud = rng.normal(size=(cell["points"], 3)).astype(np.float32) * 0.05
        class_id = resolve_class(cell["class"]).id

        def run() -> None:
            segmenter.segment(cloud, class_id, orientation=cell["orientation"], fills=cell["fills"])

    for _ in range(3):
        run()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run()
        times.append(1000 * (time.perf_counter() - t0))
    return {"ms": float(np.median(times)), "rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def in_subprocess(cell: dict, weights: Path, repeats: int) -> dict:
    """``measure`` in a fresh interpreter: peak memory is per process."""
    out = subprocess.run(
        [sys.executable, __file__, "--weights", str(weights), "--repeats", str(repeats), "--cell", json.dumps(cell)],
        check=True,
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", type=Path, default=ROOT / "weights" / "graspseg_dgcnn.pt")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--out", type=Path, default=Path("docs/passes.md"))
    parser.add_argument("--cell", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.cell:
        print(json.dumps(measure(json.loads(args.cell), args.weights, args.repeats)))
        return
    from model.inference import FRAMES_PER_PASS

    t0 = time.perf_counter()
    lines = [
        "# Frames a forward pass",
        "",
        f"Made by `python bench/passes.py` ({{elapsed:.0f}} s, two threads); medians of {args.repeats} runs, and the peak "
        "resident memory of a process that ran only that cell. The service runs "
        f"{FRAMES_PER_PASS} frame a pass (`model.inference.FRAMES_PER_PASS`).",
        "",
        "## The network's forward",
        "",
        "| frames | all in one pass: ms | one a pass: ms | all in one pass: peak MiB | one a pass: peak MiB |",
        "|---|---|---|---|---|",
    ]
    for frames in FRAMES:
        one = in_subprocess({"kind": "forward", "frames": frames, "per_pass": "all"}, args.weights, args.repeats)
        each = in_subprocess({"kind": "forward", "frames": frames, "per_pass": "one"}, args.weights, args.repeats)
        lines.append(f"| {frames} | {one['ms']:.0f} | {each['ms']:.0f} | {one['rss_mib']:.0f} | {each['rss_mib']:.0f} |")
    lines += [
        "",
        "## Whole requests (`Segmenter.segment`, no HTTP)",
        "",
        "| request | frames | all in one pass: ms | one a pass: ms | all in one pass: peak MiB | one a pass: peak MiB |",
        "|---|---|---|---|---|---|",
    ]
    for label, points, class_name, orientation, fills, frames in REQUESTS:
        cell = {"kind": "request", "points": points, "class": class_name, "orientation": orientation, "fills": fills, "frames": frames}
        one = in_subprocess({**cell, "per_pass": "all"}, args.weights, args.repeats)
        each = in_subprocess({**cell, "per_pass": "one"}, args.weights, args.repeats)
        lines.append(f"| {label} | {frames} | {one['ms']:.0f} | {each['ms']:.0f} | {one['rss_mib']:.0f} | {each['rss_mib']:.0f} |")
    lines[2] = lines[2].replace("{elapsed:.0f}", f"{time.perf_counter() - t0:.0f}")
    text = "\n".join(lines) + "\n"
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
