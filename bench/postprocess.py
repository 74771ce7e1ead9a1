"""Does post-processing the network's probabilities raise IoU? Three cheap rules, measured.

    python bench/postprocess.py [--weights weights/graspseg_dgcnn.pt] [--data data] [--out docs/postprocess.md]

1. Smoothing along the mesh (``model.geometry.smoothing``): each point's graspable probability is
   blended with the mean over its first k mesh neighbours (the transform block's, so it costs no
   extra search), ``p <- (1 - a) p + a mean(p[neighbours])``, repeated. Neighbouring surface points
   usually share a label, so isolated wrong points should flip; small parts (mug handles) may be
   eroded. The rule best on validation is the one export records in the card and the service
   applies (``SERVED_SMOOTHING``); this prints whether the card's rule is still the best.
2. A per-class decision threshold: a logit shift per class added to the graspable score before
   the smoothing and the 0.5 threshold, chosen on validation with the card's smoothing after it, as
   it would be served (the card's ``postprocess.logit_shift``). Worth it only if the network's 0.5
   is not where IoU peaks for a class.
3. One end segment (``model.geometry.end_segment``): a class's graspable part re-drawn as the
   segment at one end of the cloud's principal axis, the end nearer the served part and as many
   points as it has, after the card's shift and smoothing. Worth it for a class whose graspable
   part ends the object along its length, where the network marks a stretch in the middle or
   bits at both ends. Every class is tried alone; only ``END_CLASSES``, whose graspable part
   ends the object along its longest axis on every sub-type, can be kept, where their validation
   mean rises (the card's ``postprocess.end_segment.classes``). A bottle's cap ends it along its
   height, but a short wide bottle's longest axis lies across it.

All three are chosen on validation, by the mean over the clean split and its objects as single views
and voxel maps (the sets a training run keeps its epoch by, ``model.training.train.Validation``),
and then read on the test sets, never chosen there. Every row starts from the network's own
probabilities, whatever the card serves.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch
from scipy.special import expit, logit

from model.classes import CLASSES
from model.data.dataset import load_split
from model.evaluation.evaluate import EVAL_SETS, scores_table
from model.evaluation.predict import predict_graspable, score, split_probabilities
from model.geometry.end_segment import EndSegment
from model.geometry.smoothing import MeshSmoothing
from model.threshold import LogitShift
from model.training.train import Validation
from model.weights import DEFAULT_WEIGHTS, load_torchscript

# (k neighbours, blend a, rounds)
SMOOTHING = (
    (5, 0.5, 1), (10, 0.5, 1), (10, 0.8, 1), (20, 0.3, 1), (20, 0.5, 1),
    (20, 0.7, 1), (20, 0.8, 1), (20, 1.0, 1), (20, 0.3, 3), (20, 0.5, 2),
)  # fmt: skip
SHIFTS = np.round(np.arange(-1.5, 2.01, 0.25), 2)
VAL_KINDS = ("single_view", "voxel")  # validation objects as clients send them, as training scores them
CHOICE = ("val", *[f"val_{kind}" for kind in VAL_KINDS])  # rules are chosen by the mean over these
# classes whose graspable part ends the object along its longest axis (a knife's handle, a pair
# of scissors' rings), the only ones the end segment may serve
END_CLASSES = ("knife", "scissors")
SETS = (*CHOICE, *[s for s in EVAL_SETS if s != "test_so3"])  # the SO(3) set needs the pose found first


def shifted(probs: np.ndarray, class_ids: np.ndarray, shift: dict[int, float]) -> np.ndarray:
    """Probabilities after adding each class's logit shift to the graspable score."""
    return expit(logit(probs.astype(np.float64)) + np.array([shift.get(int(c), 0.0) for c in class_ids])[:, None])


def unchanged(probs: np.ndarray, neighbours: np.ndarray, class_ids: np.ndarray, *_) -> np.ndarray:
    """The network's probabilities as they are."""
    return probs


def smoothed(rule: tuple[int, float, int]):
    """The probabilities under one smoothing rule from ``SMOOTHING``."""
    return lambda probs, neighbours, class_ids, *_: MeshSmoothing(*rule).apply(probs, neighbours)


def with_shifts(shift: dict[int, float]):
    """The probabilities under per-class logit shifts."""
    return lambda probs, neighbours, class_ids, *_: shifted(probs, class_ids, shift)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS)
    parser.add_argument("--data", type=Path, default=Path("data"))
    parser.add_argument("--out", type=Path, default=Path("docs/postprocess.md"))
    args = parser.parse_args(argv)
    torch.set_num_threads(2)
    network, card = load_torchscript(args.weights)
    served = MeshSmoothing.from_card(card)
    card_shift = LogitShift.from_card(card)
    card_end = EndSegment.from_card(card)
    k, method, cache_dir = int(card["k"]), card["neighbourhood"]["method"], args.data / "cache"
    graph = card["neighbourhood"].get("graph", "delaunay")
    sets = {}
    for name in [s for s in SETS if s not in CHOICE[1:]]:
        split = load_split(args.data / f"{name}.npz")
        scored = split_probabilities(network, k, method, split, name, cache_dir, graph=graph)
        sets[name] = (scored.probs, scored.labels, scored.neighbours, split.class_ids, scored.points)
    # the validation objects as clients send them, the very clouds a training run is scored on
    validation = Validation.load({"k": k, "neighbourhood": method, "graph": graph, "val_kinds": list(VAL_KINDS)}, args.data)
    for v in validation.sets[1:]:
        probs = predict_graspable(network, v.points, v.class_ids, v.neighbours)
        sets[f"val_{v.name}"] = (probs, v.labels, v.neighbours, v.class_ids, v.points)

    def scores(name: str, rule):
        """A rule's probabilities scored by the evaluation's one threshold (``score``)."""
        probs, labels, neighbours, class_ids, points = sets[name]
        return score(rule(probs, neighbours, class_ids, points), labels, class_ids)

    def chosen_by(rule) -> float:
        """The mean gmIoU over the validation sets rules are chosen by."""
        return float(np.mean([scores(name, rule).gmiou for name in CHOICE]))

    def class_choice(rule, class_name: str) -> float:
        return float(np.mean([scores(name, rule).per_class[class_name] for name in CHOICE]))

    def gm_row(label: str, rule) -> str:
        return f"| {label} | {chosen_by(rule):.2f} | " + " | ".join(f"{scores(n, rule).gmiou:.2f}" for n in SETS) + " |"

    lines = [
        "# Post-processing the probabilities",
        "",
        "Generated by `python bench/postprocess.py` for weights "
        f"`{card['sha256'][:16]}…` ({card['version']}). gmIoU in percent, one view, pose given (`orientation=up`). Rules "
        "are chosen on validation, by the mean over " + ", ".join(f"`{n}`" for n in CHOICE) + " (the clean split, its "
        "objects as single views and as voxel maps), and only read on the test sets; every row starts from the network's "
        "own probabilities. The card serves: "
        + (served.tag() if served else "no smoothing")
        + "; logit shift "
        + (card_shift.spec() if card_shift else "none")
        + "; end segment "
        + (", ".join(card_end.classes) if card_end else "none")
        + ".",
        "",
        "## Smoothing along the mesh: k neighbours, blend a, rounds",
        "",
        "| rule | validation mean | " + " | ".join(SETS) + " |",
        "|---" * (len(SETS) + 2) + "|",
        gm_row("none (the network alone)", unchanged),
    ]
    for kk, blend, rounds in SMOOTHING:
        lines.append(gm_row(f"k {kk}, a {blend}, {rounds} round(s)", smoothed((kk, blend, rounds))))
    best = max(SMOOTHING, key=lambda rule: chosen_by(smoothed(rule)))
    verdict = "the card's rule" if served == MeshSmoothing(*best) else "not the card's rule: re-export with --smoothing"
    lines += ["", f"Per class, the rule best on validation (k {best[0]}, a {best[1]}, {best[2]} round(s); {verdict}) against none:", ""]
    rows = []
    for name in SETS:
        rows.append((f"{name}, none", scores(name, unchanged), ""))
        rows.append((f"{name}, smoothed", scores(name, smoothed(best)), ""))
    lines += scores_table(rows, first_column="set, rule")

    def then_served(rule):
        """``rule``, then the card's smoothing (if it serves one), as the service would apply both."""
        return rule if served is None else lambda p, n, c, *_: served.apply(rule(p, n, c), n)

    chosen: dict[int, float] = {}
    for cls in CLASSES:
        # chosen as it would be served: the shift, then the card's smoothing
        by_shift = [class_choice(then_served(with_shifts({cls.id: float(s)})), cls.name) for s in SHIFTS]
        chosen[cls.id] = float(SHIFTS[int(np.argmax(by_shift))])
    lines += [
        "",
        "## A per-class logit shift, chosen on validation",
        "",
        "Shifts tried: " + ", ".join(f"{s:g}" for s in SHIFTS) + ".",
        "Chosen: " + ", ".join(f"{c.name} {chosen[c.id]:g}" for c in CLASSES) + ".",
        "",
        "| rule | validation mean | " + " | ".join(SETS) + " |",
        "|---" * (len(SETS) + 2) + "|",
        gm_row("none (the network alone)", unchanged),
        gm_row("per-class shift", with_shifts(chosen)),
    ]
    if served is not None:  # what would be served: the shift, then the card's smoothing
        lines += [
            gm_row(f"the card's smoothing ({served.tag()})", lambda p, n, c, *_: served.apply(p, n)),
            gm_row("per-class shift, then the card's smoothing", then_served(with_shifts(chosen))),
        ]
    served_shift = {} if card_shift is None else {c.id: card_shift.offset(c.id) for c in CLASSES}
    if served_shift != {c.id: chosen[c.id] for c in CLASSES}:  # the card was set otherwise (docs/model.md says why)
        lines.append(gm_row("the card's shift, then its smoothing (as served)", then_served(with_shifts(served_shift))))
    as_served = then_served(with_shifts(served_shift))

    def end_segment(classes: tuple[str, ...]):
        """The card's shift and smoothing, then ``classes``' parts drawn as one end segment."""
        rule = EndSegment(classes)
        return lambda p, n, c, x: np.stack([rule.apply(q, y, int(i)) for q, y, i in zip(as_served(p, n, c), x, c)])

    gains = {cls.name: class_choice(end_segment((cls.name,)), cls.name) - class_choice(as_served, cls.name) for cls in CLASSES}
    kept = tuple(name for name, gain in gains.items() if gain > 0 and name in END_CLASSES)
    lines += [
        "",
        "## One end segment, after the card's shift and smoothing",
        "",
        "Each class alone, its validation mean with the rule minus without: "
        + ", ".join(f"{name} {gain:+.2f}" for name, gain in gains.items())
        + ". Kept, of "
        + ", ".join(END_CLASSES)
        + " (the classes whose part ends them along their longest axis): "
        + (", ".join(kept) or "none")
        + ("" if set(kept) == set(card_end.classes if card_end else ()) else " (not the card's: re-export with --end-segment)")
        + ".",
        "",
        "| rule | validation mean | " + " | ".join(SETS) + " |",
        "|---" * (len(SETS) + 2) + "|",
        gm_row("the card's shift, then its smoothing", as_served),
        gm_row("then one end segment for " + (", ".join(kept) or "no class"), end_segment(kept)),
        "",
    ]
    rows = []
    for name in SETS:
        rows.append((f"{name}, without", scores(name, as_served), ""))
        rows.append((f"{name}, with", scores(name, end_segment(kept)), ""))
    lines += scores_table(rows, first_column="set, end segment")
    text = "\n".join(lines) + "\n"
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
