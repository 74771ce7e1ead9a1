"""The evaluation command: the paper's Table 1 layout for the test split and its variants.

graspseg-evaluate [--weights weights/graspseg_dgcnn.pt] [--data data]
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from model.classes import class_names
from model.data.dataset import VARIANTS, Split, load_split
from model.evaluation.predict import IDENTITY, Network, predict_graspable, score
from model.geometry.pose import UpPrior
from model.geometry.smoothing import MeshSmoothing
from model.geometry.views import MAX_VIEWS, served_views
from model.metrics import SegmentationScores, summarize
from model.training.data import cached_subsets, take_subsets

EVAL_SETS = ("test", *[f"test_{v}" for v in VARIANTS])
# the SO(3) set again, with the pose taken as unknown and found (the service's orientation=any)
POSE_FOUND = "test_so3_orientation_any"


class SplitProbabilities(NamedTuple):
    """What scoring a split saw, for analyses that need more than the scores: the points scored
    (S, P, 3), their labels (S, P), the mesh neighbours the network was given (S, P, k) (a
    post-processing rule reuses them, as the service does) and the graspable probabilities (S, P)."""

    points: np.ndarray
    labels: np.ndarray
    neighbours: np.ndarray
    probs: np.ndarray


def split_probabilities(
    network: Network,
    k: int,
    method: str,
    split: Split,
    name: str,
    cache_dir: Path,
    points: int | None = None,
    up_prior: UpPrior | None = None,
    views: Sequence[np.ndarray] = IDENTITY,
    smoothing: MeshSmoothing | None = None,
) -> SplitProbabilities:
    """One split scored by the network; neighbourhoods are cached under ``cache_dir`` by ``name``.
    With ``up_prior`` the pose is found first, as for the service's ``orientation=any``; ``views``
    and ``smoothing`` as in ``predict_graspable``."""
    cache = cached_subsets(split, name, points or split.points.shape[1], 1, k, method, cache_dir)
    pts, labels = take_subsets(split, cache)
    nbr = np.asarray(cache.neighbours[:, 0])
    probs = predict_graspable(network, pts, split.class_ids, nbr, up_prior=up_prior, views=views, smoothing=smoothing)
    return SplitProbabilities(pts, labels, nbr, probs)


def evaluate_split(
    network: Network,
    k: int,
    method: str,
    split: Split,
    name: str,
    cache_dir: Path,
    points: int | None = None,
    up_prior: UpPrior | None = None,
    views: Sequence[np.ndarray] = IDENTITY,
    smoothing: MeshSmoothing | None = None,
) -> SegmentationScores:
    """Scores of one network on one split (``split_probabilities`` scored with the one IoU)."""
    scored = split_probabilities(network, k, method, split, name, cache_dir, points, up_prior, views, smoothing)
    return score(scored.probs, scored.labels, split.class_ids)


def cached_scores(
    network: Network,
    card: dict,
    split: Split,
    name: str,
    cache_dir: Path,
    points: int | None,
    use_cache: bool = True,
    views: int = 1,
    smoothing: MeshSmoothing | None = None,
) -> tuple[SegmentationScores, bool]:
    """Scores of exported weights on one set, kept under ``cache_dir`` by the weights' sha256 and
    the set's fingerprint, so a rerun, or the report after ``graspseg-evaluate``, evaluates only
    what it has not seen. ``views``: served test-time views averaged (``model.geometry.views``);
    ``smoothing``: the rule applied after the network (``model.geometry.smoothing``), None for the
    network alone. Returns the scores and whether they came from the cache."""
    suffix = (f"_v{views}" if views > 1 else "") + (f"_s{smoothing.tag()}" if smoothing else "")
    path = cache_dir / f"scores_{card['sha256'][:16]}_{name}_{split.fingerprint()}_p{points or split.points.shape[1]}{suffix}.npz"
    if use_cache and path.exists():
        with np.load(path) as z:
            return summarize(z["per_object"], z["class_ids"]), True
    k, method = int(card["k"]), card["neighbourhood"]["method"]
    scores = evaluate_split(network, k, method, split, name, cache_dir, points, views=served_views(views), smoothing=smoothing)
    cache_dir.mkdir(parents=True, exist_ok=True)
    np.savez(path, per_object=scores.per_object, class_ids=scores.class_ids)
    return scores, False


def evaluate_sets(
    network: Network,
    k: int,
    method: str,
    data_dir: Path,
    sets: tuple[str, ...] = EVAL_SETS,
    points: int | None = None,
    up_prior: UpPrior | None = None,
    card: dict | None = None,
    views: int = 1,
    use_cache: bool = True,
    smoothing: MeshSmoothing | None = None,
) -> dict[str, SegmentationScores]:
    """Scores of one network on each named split file that exists under ``data_dir``.

    ``points`` below the stored 2,048 evaluates on a fixed random subset of each shape. With
    ``up_prior`` the SO(3) set is scored a second time with the pose found (``POSE_FOUND``). With
    the weights' ``card`` the plain sets' scores are cached by sha256 (``cached_scores``); the
    pose-found row is always computed, as it depends on the card's prior and the code's weight.
    ``views`` > 1 averages that many served test-time views, as a request's ``views`` does.
    ``use_cache=False`` scores every set again (and refreshes the cache): the cache is keyed by
    weights and data, so it cannot see a change in how the code predicts. ``smoothing`` is applied
    after the network on every set, as the service does when the card names a rule.
    """
    out = {}
    maps = served_views(views)
    for name in sets:
        path = data_dir / f"{name}.npz"
        if path.exists():
            split = load_split(path)
            if card is not None:
                out[name] = cached_scores(network, card, split, name, data_dir / "cache", points, use_cache, views, smoothing)[0]
            else:
                out[name] = evaluate_split(network, k, method, split, name, data_dir / "cache", points, views=maps, smoothing=smoothing)
            if name == "test_so3" and up_prior is not None:
                out[POSE_FOUND] = evaluate_split(network, k, method, split, name, data_dir / "cache", points, up_prior, maps, smoothing)
    return out


def scores_table(rows: list[tuple[str, SegmentationScores, str]], *, first_column: str = "method", extra_header: str = "") -> list[str]:
    """Markdown lines in the paper's Table 1 layout: a label, gmIoU, each class's mIoU (percent,
    – for a class the set lacks) and an optional extra column."""
    names = class_names()
    head = f"| {first_column} | gmIoU | " + " | ".join(names) + " |" + (f" {extra_header} |" if extra_header else "")
    lines = [head, "|---" * (len(names) + 2 + bool(extra_header)) + "|"]
    for label, s, extra in rows:
        cells = " | ".join(f"{s.per_class[n]:.2f}" if n in s.per_class else "–" for n in names)
        lines.append(f"| {label} | {s.gmiou:.2f} | {cells} |" + (f" {extra} |" if extra_header else ""))
    return lines


def table(results: dict[str, SegmentationScores]) -> str:
    """Markdown: one row per evaluation set."""
    return "\n".join(scores_table([(name, s, "") for name, s in results.items()], first_column="test set"))


def as_metrics(results: dict[str, SegmentationScores]) -> dict:
    """JSON-ready metrics for the weights card."""
    return {
        name: {"gmiou": round(s.gmiou, 2), "class_miou": {k: round(v, 2) for k, v in s.per_class.items()}} for name, s in results.items()
    }


def main(argv: list[str] | None = None) -> None:
    from model.weights import DEFAULT_WEIGHTS, card_path, load_torchscript

    parser = argparse.ArgumentParser(description="Evaluate exported weights on the test split and its variants.")
    parser.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS)
    parser.add_argument("--data", type=Path, default=Path("data"))
    parser.add_argument("--json", action="store_true", help="print metrics as JSON as well")
    parser.add_argument("--write-card", action="store_true", help="record the metrics in the weights card")
    parser.add_argument("--sets", nargs="+", default=list(EVAL_SETS), choices=EVAL_SETS, help="which test sets (default: all)")
    parser.add_argument(
        "--views", type=int, default=1, choices=range(1, MAX_VIEWS + 1), help="test-time views averaged, as a request's views (default 1)"
    )
    parser.add_argument("--no-cache", action="store_true", help="score every set again instead of reusing scores kept by sha256")
    parser.add_argument(
        "--network-only", action="store_true", help="leave out the smoothing the card names (postprocess.smoothing): the network alone"
    )
    args = parser.parse_args(argv)
    if args.write_card and (args.views != 1 or args.network_only):
        parser.error("the card records what a plain request is served: --write-card needs --views 1 and no --network-only")
    if not (args.data / "test.npz").exists():
        raise SystemExit(f"no test split under {args.data}: run `graspseg-dataset --out {args.data}` first")
    network, card = load_torchscript(args.weights)
    prior = UpPrior.from_card(card) if "pose" in card else None
    k, method = int(card["k"]), card["neighbourhood"]["method"]
    smoothing = None if args.network_only else MeshSmoothing.from_card(card)
    sets = tuple(args.sets)
    results = evaluate_sets(
        network, k, method, args.data, sets, up_prior=prior, card=card, views=args.views, use_cache=not args.no_cache, smoothing=smoothing
    )
    viewed = f", {args.views} test-time views averaged" if args.views > 1 else ""
    served = f", smoothed along the mesh {smoothing.tag()}" if smoothing else ", the network alone (no smoothing)"
    print(f"weights {args.weights} sha256 {card['sha256']}{viewed}{served}")
    print(table(results))
    if args.json:
        print(json.dumps(as_metrics(results)))
    if args.write_card:
        path = card_path(args.weights)
        card = json.loads(path.read_text())
        card["metrics"] = {
            "test_sets": as_metrics(results),
            "points": int(card["points"]),
            "smoothing": smoothing.as_card() if smoothing else None,
            "command": f"graspseg-evaluate --weights {args.weights} --data {args.data} --sets {' '.join(args.sets)}",
        }
        path.write_text(json.dumps(card, indent=2) + "\n")
        print(f"wrote the metrics into {path}")


if __name__ == "__main__":
    main()
