"""How the up axis is chosen for ``orientation=any``, and the weight that choice uses.

    python bench/pose.py [--weights weights/graspseg_dgcnn.pt] [--data data] [--out docs/pose.md]

The validation split is put in random SO(3) poses (its own seed, not the test variant's); each
shape is labelled under its six up candidates (model.geometry.pose), and the candidate is picked
by the prior alone, by confidence alone, and by the prior plus confidence at a sweep of weights,
with and without passing over candidates whose graspable share is outside the class's range.
The weight is chosen on validation only; the test SO(3) set is shown beside it, as is the oracle
(the best candidate by true IoU), which bounds what any choice among these candidates can reach.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch
from latency import segment_latency

from model.card import ModelCard, NeighbourhoodCard
from model.classes import class_names
from model.data.cache import cached_subsets, take_subsets
from model.data.dataset import load_split, make_variant
from model.evaluation.predict import candidate_probabilities
from model.geometry.pose import UpPrior
from model.inference import Segmenter
from model.metrics import object_ious, summarize
from model.weights import DEFAULT_WEIGHTS, load_torchscript

WEIGHTS = (0.0, 10.0, 30.0, 100.0, 300.0, 1000.0)
VAL_SO3_SEED = 4321


def shown(path: Path) -> str:
    """A path as the command line in the repository root would give it."""
    try:
        return str(path.resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def per_candidate(network, card: dict, split, name: str, cache_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """(S, 6) IoU of each candidate's labels and (S, 6, N) their probabilities."""
    method, graph = card["neighbourhood"]["method"], NeighbourhoodCard.model_validate(card["neighbourhood"]).graph
    cache = cached_subsets(split, name, split.points.shape[1], 1, int(card["k"]), method, cache_dir, graph=graph)
    pts, labels = take_subsets(split, cache)
    _, probs = candidate_probabilities(network, pts, split.class_ids, cache.neighbours[:, 0])
    ious = np.stack([object_ious(probs[:, j] > 0.5, labels) for j in range(probs.shape[1])], axis=1)
    return ious, probs


def chosen_scores(ious: np.ndarray, probs: np.ndarray, class_ids: np.ndarray, prior: UpPrior, weight: float | None, share: bool):
    """gmIoU and class mIoUs of one rule; ``weight=None`` is confidence alone (a flat prior);
    ``share``: candidates outside the class's graspable-share range are passed over."""
    rows = np.arange(len(ious))
    used = prior if share else UpPrior(prior.rank_counts)
    if weight is None:
        used = UpPrior(np.zeros_like(prior.rank_counts), used.share_range)
    pick = [used.choose(p, int(c), 1.0 if weight is None else weight) for p, c in zip(probs, class_ids, strict=True)]
    return summarize(ious[rows, pick], class_ids)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS)
    parser.add_argument("--data", type=Path, default=Path("data"))
    parser.add_argument("--out", type=Path, default=Path("docs/pose.md"))
    args = parser.parse_args(argv)
    torch.set_num_threads(2)
    network, card = load_torchscript(args.weights)
    prior = UpPrior.from_card(card)
    cache_dir = args.data / "cache"
    t0 = time.perf_counter()
    val = make_variant("so3", load_split(args.data / "val.npz"), seed=VAL_SO3_SEED)
    sets = {"validation, SO(3)": (val, "val_so3"), "test, SO(3)": (load_split(args.data / "test_so3.npz"), "test_so3")}
    results = {label: (*per_candidate(network, card, split, name, cache_dir), split.class_ids) for label, (split, name) in sets.items()}
    rules = [("prior alone (weight 0)", 0.0, False), ("confidence alone", None, False)]
    rules += [(f"prior + {w:g} x confidence", w, False) for w in WEIGHTS[1:]]
    rules += [(f"prior + {w:g} x confidence, share in range", w, True) for w in WEIGHTS]
    names = class_names()
    lines = [
        "# Finding the up axis (`orientation=any`)",
        "",
        f"Made by `python bench/pose.py --weights {shown(args.weights)}` (weights sha256 {card['sha256'][:16]}…), "
        f"{time.perf_counter() - t0:.0f} s on two CPU cores. gmIoU in percent; the validation split is put in random "
        f"poses with seed {VAL_SO3_SEED}. The card serves weight {prior.weight:g} with the share rule (model.geometry.pose); "
        "a rule is chosen on the validation column only. Every row is the network alone (no logit shift or smoothing).",
        "",
        "| rule | " + " | ".join(results) + " | test, SO(3): " + ", ".join(names) + " |",
        "|---" * (len(results) + 2) + "|",
    ]
    validation: dict[tuple[float | None, bool], tuple[str, float]] = {}  # (weight, share) -> label, gmIoU
    for label, weight, share in rules:
        scores = [chosen_scores(ious, probs, cids, prior, weight, share) for ious, probs, cids in results.values()]
        validation[weight, share] = label, scores[0].gmiou
        test = scores[-1]
        lines.append(
            f"| {label} | "
            + " | ".join(f"{s.gmiou:.2f}" for s in scores)
            + " | "
            + ", ".join(f"{test.per_class[n]:.1f}" for n in names)
            + " |"
        )
    oracle = [summarize(ious.max(axis=1), cids) for ious, _, cids in results.values()]
    lines.append(
        "| oracle: best candidate by true IoU | "
        + " | ".join(f"{s.gmiou:.2f}" for s in oracle)
        + " | "
        + ", ".join(f"{oracle[-1].per_class[n]:.1f}" for n in names)
        + " |"
    )
    best, best_score = max(validation.values(), key=lambda rule: rule[1])
    _, card_score = validation.get((prior.weight, True), ("", float("nan")))
    lines += ["", f"Best on validation: {best} ({best_score:.2f}); the card's rule scores {card_score:.2f} there."]
    served = Segmenter(network, ModelCard.parse(card))
    latency = segment_latency(served, sets["test, SO(3)"][0], {o: {"orientation": o} for o in ("up", "any")})
    lines += [
        "",
        f"Cost on the request path (`Segmenter.segment`, 20 test clouds, median, {torch.get_num_threads()} threads): "
        f"orientation=up {latency['up']:.0f} ms, orientation=any {latency['any']:.0f} ms "
        "(the six candidates share one mesh and run as one batch).",
    ]
    text = "\n".join(lines) + "\n"
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
