"""Would test-time augmentation pay for itself? Views of each cloud scored alone and averaged.

    python bench/tta.py [--weights weights/graspseg_dgcnn.pt] [--data data] [--split val]

Each view is a map applied after the canonical frame the network sees (identity, a mirror
across the frame's main axis, yaw of +-15 deg, a mirror along it, a half turn): mirrors and
rigid maps keep the mesh neighbourhoods, so a view costs one forward pass and no mesh. The
service averages the first n of ``SERVED`` when a request asks for ``views=n``: this command
measured which views those should be and what each buys, at how many forwards per request.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch
from latency import segment_latency

from model.card import ModelCard, NeighbourhoodCard
from model.data.dataset import load_split
from model.evaluation.predict import score, split_probabilities
from model.geometry.views import MAX_VIEWS, SERVED, VIEWS
from model.inference import Segmenter
from model.metrics import SegmentationScores
from model.weights import DEFAULT_WEIGHTS, load_torchscript

# averages of views, each a tuple of VIEWS' names; a row's forwards are its number of views.
# SERVED[:n] is what a request's views=n gets.
ENSEMBLES = (*(SERVED[:n] for n in range(2, len(SERVED) + 1)), ("identity", "yaw +15", "yaw -15"))


def row(name: str, forwards: int, scores: SegmentationScores) -> str:
    return f"| {name} | {forwards} | {scores.gmiou:.2f} | " + " | ".join(f"{v:.2f}" for v in scores.per_class.values()) + " |"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS)
    parser.add_argument("--data", type=Path, default=Path("data"))
    parser.add_argument("--split", default="val", help="a split file under --data (choose by validation, not test)")
    args = parser.parse_args(argv)
    torch.set_num_threads(2)
    network, card = load_torchscript(args.weights)
    split = load_split(args.data / f"{args.split}.npz")
    k, method, points = int(card["k"]), card["neighbourhood"]["method"], int(card["points"])
    probs, labels = {}, None
    for name, view in VIEWS.items():
        graph = NeighbourhoodCard.model_validate(card["neighbourhood"]).graph
        scored = split_probabilities(network, k, method, split, args.split, args.data / "cache", points, view=view, graph=graph)
        labels, probs[name] = scored.labels, scored.probs
    print(f"weights {args.weights} sha256 {card['sha256'][:16]}…, split {args.split}, {len(split)} shapes")
    first = score(probs["identity"], labels, split.class_ids)
    print("| views | forwards | gmIoU | " + " | ".join(first.per_class) + " |")
    print("|---|---|---|" + "---|" * len(first.per_class))
    for name in VIEWS:
        print(row(name, 1, score(probs[name], labels, split.class_ids)))
    for names in ENSEMBLES:
        mean = np.mean([probs[n] for n in names], axis=0)
        print(row(" + ".join(names), len(names), score(mean, labels, split.class_ids)))
    latency = segment_latency(Segmenter(network, ModelCard.parse(card)), split, {n: {"views": n} for n in range(1, MAX_VIEWS + 1)})
    print("\n| views (a request's `views`) | ms per request, median of 20, without HTTP |\n|---|---|")
    for n, ms in latency.items():
        print(f"| {n} | {ms:.0f} |")


if __name__ == "__main__":
    main()
