"""Should a knife's end segment be checked or its edge moved? A rule's settings scored as served.

    python bench/end_rules.py end_check [--weights weights/graspseg_dgcnn.pt] [--data data]
    python bench/end_rules.py width_step [...]
    python bench/end_rules.py guard_step [...]

Three rules refine a part the card draws as an end segment (knives), after it:

- ``end_check`` (``model.geometry.end_check``) draws the segment from the other end of the
  principal axis where the network's graspable probability over the last ``tail`` of the length
  at its own end exceeds the other end's by less than ``margin`` and the other end holds more
  than ``ratio`` times as many points;
- ``width_step`` (``model.geometry.width_step``) moves the segment's edge, within ``window`` of
  the network's, to where the spread across the object over ``band`` on the part's side falls
  furthest below that on the other side;
- ``guard_step`` (``model.geometry.guard_step``) ends the segment where a guard begins (a
  ``slice`` of the length whose spread across the object is ``factor`` times its neighbours')
  that the network's part runs over.

The rule is tried with every setting of its grid on the classes the card draws as an end
segment (the others have no end segment to refine), for the validation objects and, when the
folder is there, the real objects of ``../shared/realdata`` (read in place), each sent as every
client protocol, with the cloud the evaluation sends it, through the served path (the card's
rules; its own setting of this rule, if any, left out of the "without" column). On validation
the network is almost always sure of a generated knife's end, so for the end check the real
objects decide most of the choice: a class's gain is its mean over the protocols on validation
plus, where it has real objects, that on them. A class takes the rule where it gains ``MARGIN``
or more and neither set loses: a rule that moves a whole part (the end check) and loses has made
an end wrong that was right, which a gain elsewhere does not pay for. The setting suggested is
the one with the largest summed gain over the classes that take it. Never tuned on a test split. Writes
``docs/<rule>.md``.
"""

from __future__ import annotations

import argparse
import itertools
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from served import comparison, protocol_mean, served_arguments, served_segmenter, write_page

from model.data.dataset import load_split
from model.data.protocols import PROTOCOLS
from model.evaluation.protocols import LabelledObject, ProtocolScores, real_objects, score_protocols, synthetic_objects
from model.geometry.end_check import EndCheck
from model.geometry.end_segment import EndSegment
from model.geometry.guard_step import GuardStep
from model.geometry.width_step import WidthStep
from model.inference import Segmenter

MARGIN = 0.25  # mIoU points: under it a gain is not told from noise on 30 objects


@dataclass(frozen=True)
class Grid:
    """A rule and the values of its settings tried, each setting named as the rule's field, in
    the order of the rule's fields after ``classes``."""

    rule: type[EndSegment]
    title: str
    settings: tuple[str, ...]
    values: tuple[tuple[float, ...], ...]


GRIDS = {
    # margin in mean graspable probability, tail a share of the length, ratio of the ends' point
    # counts (margins under 0.5 and tails over 0.1 lost on real knives, margin 1 on validation)
    "end_check": Grid(EndCheck, "End check", ("margin", "tail", "ratio"), ((0.5, 0.75), (0.05, 0.1), (1.0, 1.25, 1.5, 2.0, 3.0))),
    # window and band in the unit sphere's units (the object's farthest point is 1 from its centre)
    "width_step": Grid(WidthStep, "Width step", ("window", "band"), ((0.06, 0.12, 0.18), (0.03, 0.06, 0.09))),
    # slice in the unit sphere's units (a 32-cell voxel map's cell is about 0.06 along a knife),
    # factor the guard's spread over its neighbours'
    "guard_step": Grid(GuardStep, "Guard step", ("slice", "factor"), ((0.06, 0.08, 0.1, 0.12), (1.25, 1.5, 2.0))),
}

Setting = tuple[float, ...]


def scores_with(segmenter: Segmenter, objects: list[LabelledObject], rule: EndSegment | None, key: str) -> dict[str, ProtocolScores]:
    """Every protocol's scores of ``objects`` served with ``rule`` as the segmenter's rule ``key``
    (the rule's card key: ``end_check``, ``width_step``, ``guard_step``)."""
    setattr(segmenter, key, rule)
    return score_protocols(segmenter, objects, progress=False)


def suggested(gains: dict[Setting, dict[str, list[float]]]) -> tuple[Setting, list[str]]:
    """From each setting's per-class gains, one per set scored (validation, real where present):
    the setting whose summed gain over the classes that take it is the largest, and those classes
    (a class takes it where its gains add up to ``MARGIN`` or more and none is below 0; none
    where no class does)."""

    def kept(by_class: dict[str, list[float]]) -> list[str]:
        return [n for n, g in by_class.items() if sum(g) >= MARGIN and min(g) >= 0.0]

    best = max(gains, key=lambda key: sum(sum(gains[key][n]) for n in kept(gains[key])))
    return best, kept(gains[best])


@dataclass(frozen=True)
class Sweep:
    """A rule's grid served on each set of objects (validation, real): per set label, the
    protocols' scores without the rule (``base``) and with each setting (``grid``), for the
    classes ``names``; what a rule's bench page reports and suggests from."""

    names: list[str]
    base: dict[str, dict[str, ProtocolScores]]
    grid: dict[Setting, dict[str, dict[str, ProtocolScores]]]

    def present(self, label: str) -> list[str]:
        """The classes of ``names`` that set ``label`` holds objects of."""
        return [n for n in self.names if n in self.base[label][PROTOCOLS[0]].scores.per_class]

    @property
    def columns(self) -> list[tuple[str, str]]:
        return [(label, n) for label in self.base for n in self.present(label)]

    def suggestion(self) -> tuple[Setting, list[str]]:
        """``suggested`` on each setting's per-class gains over the protocols' mean, a gain per set."""
        gains = {
            setting: {
                n: [protocol_mean(r[label], n) - protocol_mean(self.base[label], n) for label in self.base if n in self.present(label)]
                for n in self.names
            }
            for setting, r in self.grid.items()
        }
        return suggested(gains)

    def table(self, settings: Sequence[str]) -> list[str]:
        """Markdown: a row per setting (headed ``settings``) and a first row without the rule; each
        cell a class's protocols' mean in one set, and its gain."""
        columns = self.columns
        lines = [
            "| " + " | ".join(settings) + " | " + " | ".join(f"{n} ({label})" for label, n in columns) + " |",
            "|---" * (len(columns) + len(settings)) + "|",
            "| " + "– | " * len(settings) + " | ".join(f"{protocol_mean(self.base[label], n):.2f}" for label, n in columns) + " |",
        ]
        for setting, r in self.grid.items():
            means = [(protocol_mean(r[label], n), protocol_mean(self.base[label], n)) for label, n in columns]
            cells = [f"{mean:.2f} ({mean - without:+.2f})" for mean, without in means]
            lines.append("| " + " | ".join(f"{v:g}" for v in setting) + " | " + " | ".join(cells) + " |")
        return lines

    def comparisons(self, best: Setting, kept: list[str]) -> list[str]:
        """Markdown: per set, each protocol without and with the suggested setting (none where no
        class takes it)."""
        lines: list[str] = []
        for label in self.base if kept else ():
            title = f"{label.capitalize()}, per protocol, with the suggestion"
            lines += ["", *comparison(title, self.base[label], self.grid[best][label], self.present(label))]
        return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("rule", choices=sorted(GRIDS))
    known, rest = parser.parse_known_args(argv)
    grid_spec = GRIDS[known.rule]
    args = served_arguments(__doc__.splitlines()[0], Path(f"docs/{known.rule}.md"), rest)
    started = time.perf_counter()
    segmenter, card = served_segmenter(args.weights, memo=True)
    end = segmenter.end_segment
    if end is None:
        raise SystemExit(f"{args.weights}: the card draws no class as an end segment, so there is none to refine")
    names = list(end.classes)
    sets = {"validation": [o for o in synthetic_objects(load_split(args.data / "val.npz")) if end.applies(o.class_id)]}
    real = [o for o in real_objects(args.real) if end.applies(o.class_id)]
    if real:
        sets["real"] = real
    key = grid_spec.rule.CARD_KEY
    base = {label: scores_with(segmenter, objects, None, key) for label, objects in sets.items()}
    grid = {
        setting: {label: scores_with(segmenter, objects, grid_spec.rule(tuple(names), *setting), key) for label, objects in sets.items()}
        for setting in itertools.product(*grid_spec.values)
    }

    sweep = Sweep(names, base, grid)
    best, kept = sweep.suggestion()
    lines = [
        f"# {grid_spec.title}",
        "",
        f"Generated by `python bench/end_rules.py {known.rule}` for weights `{card['sha256'][:16]}…` ({card['version']}), "
        f"{time.perf_counter() - started:.0f} s on two CPU cores. The classes the card draws as an end segment, their "
        f"validation objects and real objects ({', '.join(f'{label}: {len(o)}' for label, o in sets.items())}) sent as "
        f"every protocol ({', '.join(PROTOCOLS)}) and served with the card's rules, the rule tried with every "
        f"{', '.join(grid_spec.settings)} of the grid. Each cell: the class's mIoU averaged over the protocols with "
        "the rule, and in brackets its gain over the served path without it (the first row).",
        "",
        *sweep.table(grid_spec.settings),
    ]
    lines += [
        "",
        f"Suggested (a class takes the rule where its gains add up to {MARGIN} or more and no set loses): "
        f"`--{key.replace('_', '-')} {','.join(kept) or 'none'}` with "
        + ", ".join(f"{name} {value:g}" for name, value in zip(grid_spec.settings, best, strict=True))
        + ".",
    ]
    write_page(args.out, lines + sweep.comparisons(best, kept))


if __name__ == "__main__":
    main()
