"""Would test-time views pay for themselves? Each view scored alone, and the averages served.

    python bench/tta.py [--weights weights/graspseg_dgcnn.pt] [--data data] [--out docs/tta.md]

Each view is a map applied after the canonical frame the network sees (identity, a mirror
across the frame's main axis, yaw of +-15 deg, a mirror along it, a half turn): mirrors and
rigid maps keep the mesh neighbourhoods, so a view costs one forward pass and no mesh. The
service averages the first n of ``SERVED`` when a request asks for ``views=n``.

Measured on the validation objects as training scores them (the clean split, single views and
voxel maps, ``model.training.train.Validation``), each view's probabilities then the card's logit
shift and smoothing, as served; and, when ``../shared/realdata`` is there, on its real objects
sent by the client protocols through the served path. A view alone that scores far below the
identity says the network depends on the exact canonical frame (what ``frame_yaw_deg`` in
training is for). A third table chooses, per object, the one view the network is surest of instead
of averaging (a rule not served: it would keep one answer where a knife's two ends look alike,
but only if confidence tells the right end). Choose by validation and the real objects, never by
the test splits.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch
from latency import segment_latency

from model.card import ModelCard
from model.classes import CLASSES
from model.data.dataset import load_split
from model.data.realdata import DEFAULT_ROOT
from model.evaluation.predict import network_probabilities, score
from model.evaluation.protocols import real_objects, score_protocol
from model.geometry.normalize import to_network_frame
from model.geometry.views import MAX_VIEWS, SERVED, VIEWS
from model.inference import Segmenter
from model.metrics import SegmentationScores
from model.training.train import Validation
from model.weights import DEFAULT_WEIGHTS, load_torchscript

REAL_PROTOCOLS = ("tabletop", "single_view", "voxel")
REAL_VIEWS = (1, 2, 3, MAX_VIEWS)
# sets of views to choose one from per object (the frame against its half turn or its mirror)
CHOICES = (("identity", "yaw 180"), ("identity", "mirror x"), ("identity", "yaw 180", "mirror x", "mirror y"))


def most_confident(probabilities: np.ndarray) -> np.ndarray:
    """(V, S, N) probabilities of V views -> (S, N): per object, the view whose probabilities lie
    furthest from 0.5 on average."""
    margin = np.abs(probabilities - 0.5).mean(axis=2)  # (V, S)
    return np.take_along_axis(probabilities, margin.argmax(axis=0)[None, :, None], axis=0)[0]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS)
    parser.add_argument("--data", type=Path, default=Path("data"))
    parser.add_argument("--real", type=Path, default=DEFAULT_ROOT, help="the real objects, read in place when present")
    parser.add_argument("--out", type=Path, default=Path("docs/tta.md"))
    args = parser.parse_args(argv)
    torch.set_num_threads(2)
    network, card = load_torchscript(args.weights)
    segmenter = Segmenter(network, ModelCard.parse(card))
    hood = card["neighbourhood"]
    graph = hood.get("graph", "delaunay")
    config = {"k": int(card["k"]), "neighbourhood": hood["method"], "graph": graph, "val_kinds": ["single_view", "voxel"]}
    validation = Validation.load(config, args.data)
    sets = {}  # set name -> (view name -> the network's probabilities), labels, class ids, neighbours, points
    for v in validation.sets:
        framed = np.stack([to_network_frame(p) for p in v.points])
        by_view = {
            name: network_probabilities(network, (framed @ view.T).astype(np.float32), v.class_ids, v.neighbours)
            for name, view in VIEWS.items()
        }
        sets[v.name] = (by_view, v.labels, v.class_ids, v.neighbours, framed)

    def scored(names: tuple[str, ...], choose: bool = False) -> dict[str, SegmentationScores]:
        out = {}
        for set_name, (by_view, labels, class_ids, neighbours, points) in sets.items():
            stacked = np.stack([by_view[n] for n in names])  # (V, S, N)
            combined = most_confident(stacked) if choose else stacked.mean(axis=0)
            served = np.stack([segmenter.postprocess(p, int(c), n, x) for p, c, n, x in zip(combined, class_ids, neighbours, points)])
            out[set_name] = score(served, labels, class_ids)
        return out

    classes = [c.name for c in CLASSES]
    header = "| views | forwards | validation mean | " + " | ".join(sets) + " | " + " | ".join(classes) + " |"
    rule = "|---" * (3 + len(sets) + len(classes)) + "|"

    def row(label: str, names: tuple[str, ...], choose: bool = False) -> str:
        s = scored(names, choose)
        per_class = [np.mean([s[n].per_class[c] for n in s]) for c in classes]
        return (
            f"| {label} | {len(names)} | {np.mean([x.gmiou for x in s.values()]):.2f} | "
            + " | ".join(f"{x.gmiou:.2f}" for x in s.values())
            + " | "
            + " | ".join(f"{x:.2f}" for x in per_class)
            + " |"
        )

    lines = [
        "# Test-time views",
        "",
        f"Generated by `python bench/tta.py` for weights `{card['sha256'][:16]}…` ({card['version']}). gmIoU in percent, "
        "pose given; every row is served as the card serves it (the views' probabilities averaged, then the logit shift "
        "and the smoothing). Validation sets: " + ", ".join(f"`{n}`" for n in sets) + "; the class columns are the "
        "mean over them.",
        "",
        "## Each view alone",
        "",
        header,
        rule,
        *[row(name, (name,)) for name in VIEWS],
        "",
        "## A request's `views=n`: the first n of the served order averaged",
        "",
        header,
        rule,
        *[row(f"`views={n}`", SERVED[:n]) for n in range(1, MAX_VIEWS + 1)],
        "",
        "## One view chosen per object, the one the network is surest of (not served)",
        "",
        "Where an end is ambiguous (a knife's handle or blade), averaging a view with its half turn blurs the two "
        "answers; choosing the view whose probabilities lie furthest from 0.5 on average would keep one.",
        "",
        header,
        rule,
        *[row(" or ".join(names), names, choose=True) for names in CHOICES],
    ]
    real = real_objects(args.real)
    if real:
        names = sorted({CLASSES[o.class_id].name for o in real}, key=lambda n: [c.name for c in CLASSES].index(n))
        lines += ["", f"## The real objects of `{args.real.name}/`, sent by the client protocols, served", ""]
        lines += ["| protocol | views | " + " | ".join(names) + " | end accuracy (%): " + ", ".join(names) + " |"]
        lines.append("|---" * (3 + len(names)) + "|")
        for protocol in REAL_PROTOCOLS:
            for n in REAL_VIEWS:
                r = score_protocol(segmenter, real, protocol, progress=False, views=n)
                lines.append(
                    f"| {protocol} | {n} | "
                    + " | ".join(f"{r.scores.per_class[c]:.2f}" for c in names)
                    + " | "
                    + ", ".join(f"{r.end_accuracy[c]:.1f}" for c in names)
                    + " |"
                )
    split = load_split(args.data / "val.npz")
    latency = segment_latency(segmenter, split, {n: {"views": n} for n in range(1, MAX_VIEWS + 1)})
    lines += ["", "## Time", "", "| `views` | ms per request, median of 20, without HTTP |", "|---|---|"]
    lines += [f"| {n} | {ms:.0f} |" for n, ms in latency.items()]
    text = "\n".join(lines) + "\n"
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
