"""Should a class's graspable edge move to the radius step? Windows and bands scored as served.

    python bench/cap_step.py [--weights weights/graspseg_dgcnn.pt] [--data data] [--out docs/cap_step.md]

The cap step (``model.geometry.cap_step``) moves the cut of a graspable part at one end of the
up axis to where the object's radius widens most, within ``window`` of the network's cut, the
radius compared over ``band`` each side. Every class is tried, with every window and band of the
grid, on the validation objects sent as every client protocol through the served path (the card's
fills, shift, smoothing and end segment first; the card's own cap step, if any, left out of the
"without" column). A class takes the rule where its mean over the protocols gains ``MARGIN`` or
more; the window and band suggested are those with the largest summed gain over the classes that
take it. The real objects of ``../shared/realdata`` (mugs, knives), when there, are scored with
the suggestion where it names their class. Choose by validation, never by the test splits.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
from served import served_arguments, served_segmenter, write_page

from model.classes import CLASSES, class_names
from model.data.dataset import load_split
from model.data.protocols import PROTOCOLS
from model.evaluation.protocols import LabelledObject, ProtocolScores, real_objects, score_protocols, synthetic_objects
from model.geometry.cap_step import CapStep
from model.inference import Segmenter

WINDOWS = (0.06, 0.09, 0.12)  # unit-sphere units: the object's farthest point is 1 from its centre
BANDS = (0.02, 0.03, 0.04)
MARGIN = 0.25  # mIoU points: under it a gain is not told from noise on 30 objects


def scores_with(segmenter: Segmenter, objects: list[LabelledObject], rule: CapStep | None) -> dict[str, ProtocolScores]:
    """Every protocol's scores of ``objects`` served with ``rule`` as the cap step."""
    segmenter.cap_step = rule
    return score_protocols(segmenter, objects, progress=False)


def protocol_mean(results: dict[str, ProtocolScores], name: str) -> float:
    """A class's mIoU, averaged over the protocols."""
    return float(np.mean([r.scores.per_class[name] for r in results.values()]))


def suggested(base: dict[str, float], grid: dict[tuple[float, float], dict[str, float]]) -> tuple[tuple[float, float], list[str]]:
    """From each class's protocol mean without the rule (``base``) and with each (window, band)
    of ``grid``: the (window, band) whose summed gain over the classes gaining ``MARGIN`` or more
    is the largest, and those classes (none where no class gains so much)."""

    def kept(means: dict[str, float]) -> list[str]:
        return [n for n in base if means[n] - base[n] >= MARGIN]

    best = max(grid, key=lambda key: sum(grid[key][n] - base[n] for n in kept(grid[key])))
    return best, kept(grid[best])


def comparison(title: str, before: dict[str, ProtocolScores], after: dict[str, ProtocolScores], names: list[str]) -> list[str]:
    """Markdown: per protocol and class, mIoU and end accuracy without and with the rule."""
    lines = [f"## {title}", "", "mIoU without -> with (end accuracy % without -> with).", ""]
    lines += ["| protocol | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    for p in before:
        cells = [
            f"{before[p].scores.per_class[n]:.2f} -> {after[p].scores.per_class[n]:.2f} "
            f"({before[p].end_accuracy[n]:.1f} -> {after[p].end_accuracy[n]:.1f})"
            for n in names
        ]
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    return lines


def main(argv: list[str] | None = None) -> None:
    args = served_arguments(__doc__.splitlines()[0], Path("docs/cap_step.md"), argv)
    segmenter, _ = served_segmenter(args.weights, memo=True)
    objects = list(synthetic_objects(load_split(args.data / "val.npz")))
    names = class_names()
    base = scores_with(segmenter, objects, None)
    grid = {
        (window, band): scores_with(segmenter, objects, CapStep(tuple(names), window, band))
        for window, band in itertools.product(WINDOWS, BANDS)
    }
    base_means = {n: protocol_mean(base, n) for n in names}
    (window, band), kept = suggested(base_means, {key: {n: protocol_mean(r, n) for n in names} for key, r in grid.items()})
    lines = [
        f"# Cap step on `{args.weights}`",
        "",
        f"Written by `python bench/cap_step.py` ({__doc__.splitlines()[0].lower()}). Validation objects, "
        f"every protocol ({', '.join(PROTOCOLS)}), served with the card's rules; the rule is tried on every class. "
        "Each cell: the class's mIoU averaged over the protocols with the rule, and in brackets its gain over the served path "
        "without it (the first row).",
        "",
        "| window | band | " + " | ".join(names) + " |",
        "|---" * (len(names) + 2) + "|",
        "| – | – | " + " | ".join(f"{base_means[n]:.2f}" for n in names) + " |",
    ]
    for (w, b), r in grid.items():
        cells = [f"{protocol_mean(r, n):.2f} ({protocol_mean(r, n) - base_means[n]:+.2f})" for n in names]
        lines.append(f"| {w:g} | {b:g} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"Suggested (validation alone; a class takes the rule where it gains {MARGIN} or more): "
        f"`--cap-step {','.join(kept) or 'none'}` with window {window:g} and band {band:g}.",
        "",
    ]
    if kept:  # the rule tried on every class above is served for these alone: the rest stay as they were
        lines += comparison("Validation, per protocol, with the suggestion", base, grid[(window, band)], kept)
    real = real_objects(args.real)
    present = [c.name for c in CLASSES if c.name in kept and any(o.class_id == c.id for o in real)]
    if present:
        rule = CapStep(tuple(kept), window, band)
        without, with_rule = scores_with(segmenter, real, None), scores_with(segmenter, real, rule)
        lines += ["", *comparison("Real objects, with the suggestion", without, with_rule, present)]
    write_page(args.out, lines)


if __name__ == "__main__":
    main()
