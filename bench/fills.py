"""How many fills should a small upload average? Each count scored, per class, as served.

    python bench/fills.py [--weights weights/graspseg_dgcnn.pt] [--data data] [--out docs/fills.md]

An upload with fewer points than the network's 2,048 is filled up by interpolated points drawn at
random (``model.geometry.resample``), so its labels depend on the draw. The service can serve
several fills, each with its own neighbourhood and the card's rules, and average their
probabilities (``Fills``, the card's ``fills``). Each object is served once with the most fills
measured; the first n fills' mean is what a card with n fills for its class serves, since fill i
is drawn from its own fixed seed and the pose is found on the first, up to float32 rounding
between batch sizes (all fills run as one batch), which can flip a label within a rounding of 0.5.

Measured on the validation objects sent as the client protocols whose clouds are small (``sparse``,
``voxel``: the clean and single-view ones have 2,048 points or more, and are not affected), and,
when ``../shared/realdata`` is there, on its real objects under every protocol. The suggested
counts come from validation alone: per class, the fewest fills whose mean over the validation
protocols is within ``MARGIN`` of the best, and one unless that gains ``MARGIN`` or more over one
fill. Choose by validation and the real objects, never by the test splits.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from latency import segment_latency

from model.card import ModelCard
from model.classes import CLASSES
from model.data.dataset import load_split
from model.data.protocols import PROTOCOLS, end_correct, sparse
from model.data.realdata import DEFAULT_ROOT
from model.evaluation.protocols import LabelledObject, real_objects, sent_objects, synthetic_objects
from model.inference import Segmenter
from model.metrics import object_iou, summarize
from model.weights import DEFAULT_WEIGHTS, load_torchscript

COUNTS = (1, 2, 3, 4, 6)
VAL_PROTOCOLS = ("sparse", "voxel")
MARGIN = 0.25  # mIoU points: under it a count's gain is not told from the draw's noise
LATENCY_POINTS = 500  # a sparse upload, as the latency table sends it


def scored(segmenter: Segmenter, objects: list[LabelledObject], protocol: str) -> dict[int, tuple[dict[str, float], dict[str, float]]]:
    """Fill count -> (class mIoU, class end accuracy in %) of ``objects`` sent as ``protocol``."""
    ious: dict[int, list[float]] = {n: [] for n in COUNTS}
    ends: dict[int, list[bool]] = {n: [] for n in COUNTS}
    class_ids = []
    for obj, cloud, seg in sent_objects(segmenter, objects, protocol, progress=False, fills=max(COUNTS)):
        for n in COUNTS:
            labels = (seg.fill_probability[:n].mean(axis=0) > 0.5).astype(np.uint8)
            ious[n].append(object_iou(labels, cloud.labels).mean)
            ends[n].append(end_correct(labels, cloud.labels, cloud.points))
        class_ids.append(obj.class_id)
    ids = np.array(class_ids)
    out = {}
    for n in COUNTS:
        end = np.array(ends[n])
        accuracy = {c.name: 100.0 * float(end[ids == c.id].mean()) for c in CLASSES if (ids == c.id).any()}
        out[n] = (summarize(np.array(ious[n]), ids).per_class, accuracy)
    return out


def suggested(validation: dict[str, dict[int, tuple[dict[str, float], dict[str, float]]]]) -> dict[str, int]:
    """Per class, the fill count the module docstring's rule picks from the validation tables."""
    out = {}
    for c in CLASSES:
        means = {n: float(np.mean([v[n][0][c.name] for v in validation.values()])) for n in COUNTS}
        best = max(means.values())
        fewest = min(n for n in COUNTS if means[n] >= best - MARGIN)
        out[c.name] = fewest if means[fewest] >= means[1] + MARGIN else 1
    return out


def table(title: str, results: dict[str, dict[int, tuple[dict[str, float], dict[str, float]]]]) -> list[str]:
    names = [c.name for c in CLASSES if any(c.name in r[1][0] for r in results.values())]
    lines = ["", f"## {title}", "", "mIoU per class, end accuracy (%) in brackets.", ""]
    lines += ["| protocol | fills | mean | " + " | ".join(names) + " |", "|---" * (3 + len(names)) + "|"]
    for protocol, by_count in results.items():
        for n, (miou, end) in by_count.items():
            cells = " | ".join(f"{miou[c]:.2f} ({end[c]:.1f})" for c in names)
            lines.append(f"| {protocol} | {n} | {np.mean([miou[c] for c in names]):.2f} | {cells} |")
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS)
    parser.add_argument("--data", type=Path, default=Path("data"))
    parser.add_argument("--real", type=Path, default=DEFAULT_ROOT, help="the real objects, read in place when present")
    parser.add_argument("--out", type=Path, default=Path("docs/fills.md"))
    args = parser.parse_args(argv)
    torch.set_num_threads(2)
    network, card = load_torchscript(args.weights)
    segmenter = Segmenter(network, ModelCard.parse(card))
    split = load_split(args.data / "val.npz")
    objects = list(synthetic_objects(split))
    validation = {p: scored(segmenter, objects, p) for p in VAL_PROTOCOLS}
    served = card.get("fills", {}).get("counts", {})
    counts = suggested(validation)
    lines = [
        "# Fills of a small upload",
        "",
        f"Generated by `python bench/fills.py` for weights `{card['sha256'][:16]}…` ({card['version']}). Every figure is "
        "served as the card serves it (pose, rules, and the card's shift and smoothing per fill), with the first n fills "
        "averaged. The card serves " + (", ".join(f"{k} {v}" for k, v in served.items()) or "one fill for every class") + ".",
        "",
        "Suggested by validation (the rule in `bench/fills.py`): " + ", ".join(f"{k} {v}" for k, v in counts.items()) + ".",
    ]
    lines += table("Validation", validation)
    real = real_objects(args.real)
    if real:
        lines += table(f"The real objects of `{args.real.name}/`", {p: scored(segmenter, real, p) for p in PROTOCOLS})
    rng = np.random.default_rng(0)
    points = [sparse(p, y, rng, (LATENCY_POINTS, LATENCY_POINTS)).points for p, y in zip(split.points, split.labels, strict=True)]
    small = replace(split, points=np.stack(points))  # the same objects sent as 500-point clouds
    latency = segment_latency(segmenter, small, {n: {"fills": n} for n in COUNTS})
    lines += ["", "## Time", "", f"| fills | ms per {LATENCY_POINTS}-point request, median of 20, without HTTP |", "|---|---|"]
    lines += [f"| {n} | {ms:.0f} |" for n, ms in latency.items()]
    text = "\n".join(lines) + "\n"
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
