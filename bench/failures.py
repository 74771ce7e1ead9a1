"""Where the shipped weights still go wrong: folded eyeglasses and the joins of a mug's handle.

    python bench/failures.py [--weights weights/graspseg_dgcnn.pt] [--data data] [--split val]
                             [--classes eyeglasses mug]

Prints, for one split: the gmIoU and each class's mIoU (train against val tells over-fitting from
what no amount of fitting mends); the eyeglasses split by how far their temples are
folded (the generator's ``fold_deg``, stored with each shape), with their IoUs; and for
mugs the share of wrongly labelled points that lie within ``NEAR`` (in the unit sphere the
network sees) of the other part, i.e. at the boundary between handle and body rather than in the
middle of either. The README's error analysis quotes this command's output.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from model.card import NeighbourhoodCard
from model.classes import resolve_class
from model.data.dataset import load_split
from model.evaluation.predict import score, split_probabilities
from model.geometry.normalize import normalize_points
from model.weights import DEFAULT_WEIGHTS, load_torchscript

FOLDED_DEG = 60.0
NEAR = 0.05


def near_boundary_share(points: np.ndarray, truth: np.ndarray, predicted: np.ndarray) -> tuple[int, int]:
    """(wrong points within NEAR of the other true part, all wrong points) for one cloud."""
    unit = normalize_points(points)[0]
    wrong = predicted != truth
    if not wrong.any() or truth.all() or not truth.any():
        return 0, int(wrong.sum())
    to_graspable = cKDTree(unit[truth]).query(unit)[0]
    to_body = cKDTree(unit[~truth]).query(unit)[0]
    other = np.where(truth, to_body, to_graspable)
    return int((wrong & (other < NEAR)).sum()), int(wrong.sum())


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS)
    parser.add_argument("--data", type=Path, default=Path("data"))
    parser.add_argument("--split", default="val", help="a split file under --data: train, val, test or a test variant")
    parser.add_argument("--classes", nargs="+", default=None, help="only these classes (the training split is large)")
    args = parser.parse_args(argv)
    network, card = load_torchscript(args.weights)
    split = load_split(args.data / f"{args.split}.npz")
    if args.classes:
        split = split.take(np.flatnonzero(np.isin(split.class_ids, [resolve_class(c).id for c in args.classes])))
    k, method = int(card["k"]), card["neighbourhood"]["method"]
    graph, cache = NeighbourhoodCard.model_validate(card["neighbourhood"]).graph, args.data / "cache"
    points, labels, _, probs = split_probabilities(network, k, method, split, args.split, cache, int(card["points"]), graph=graph)
    scores = score(probs, labels, split.class_ids)
    print(f"weights {args.weights} sha256 {card['sha256'][:16]}…, split {args.split}, {len(split)} shapes")
    print(f"gmIoU {scores.gmiou:.2f}; class mIoU: " + ", ".join(f"{name} {value:.2f}" for name, value in scores.per_class.items()))
    iou = 100.0 * scores.per_object

    eyeglasses = np.flatnonzero(split.class_ids == resolve_class("eyeglasses").id)
    if len(eyeglasses):
        folds = np.array([split.params[i]["fold_deg"] for i in eyeglasses])
        folded = folds > FOLDED_DEG
        ours = iou[eyeglasses]
        print(f"eyeglasses folded by over {FOLDED_DEG:.0f} deg: {folded.sum()} of {len(folds)}, mean IoU {ours[folded].mean():.2f}")
        print(f"eyeglasses folded less: {(~folded).sum()}, mean IoU {ours[~folded].mean():.2f}")
        lowest = np.argsort(ours)[: folded.sum()]
        print(f"of the {folded.sum()} lowest eyeglasses, {int(folded[lowest].sum())} are folded by over {FOLDED_DEG:.0f} deg")

    mugs = np.flatnonzero(split.class_ids == resolve_class("mug").id)
    if len(mugs):
        near = wrong = 0
        for i in mugs:
            n, w = near_boundary_share(points[i], labels[i].astype(bool), probs[i] > 0.5)
            near, wrong = near + n, wrong + w
        print(f"mug points labelled wrong: {wrong}, of which {near} ({near / max(wrong, 1):.0%}) within {NEAR} of the other part")


if __name__ == "__main__":
    main()
