"""A knife's handle part cut back to where a guard begins.

Why: many real knives have a guard or a bolster between handle and blade, a short stretch far
wider across the knife than both the handle and the blade beside it. A gripper cannot close on
it, and the generated knives label it with the blade, but on real voxel maps the network and the
end segment often carry the handle's part over the guard and on into the blade. Along the knife
the guard is a peak of the spread across it (along the second principal axis, the blade's
height): this rule looks for the widest slice that is at least ``factor`` times as wide as the
``BAND_SLICES`` slices on each side of it, from a tenth of the length past the part's end (a
pommel at the butt is not a guard) to the network's cut. Where one lies wholly before the cut,
the part ends where the guard begins: its first point outside the handle's cross-section, so
that the cut does not hang on where a slice starts. It only ever shortens the part, and changes
nothing where no slice stands out or where the network's cut is already in or before the guard's
slice (the generated knives, whose guards the network leaves out). Which classes take it, and
its slice length and factor, are chosen by ``bench/end_rules.py`` (``docs/guard_step.md``) and
recorded in the weights card (``postprocess.guard_step``); weights whose card names none are
served without it.

Like the other end rules it reads the principal axes and distances only, its lengths in the
network frame's unit sphere, so the labels do not depend on the units, offset or yaw the cloud
was sent in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from model.geometry.end_segment import EndSegment, from_part_end, relabel
from model.geometry.profile_step import slice_stds

# ``bench/end_rules.py``'s choice: slice length in the unit sphere's units (radius 1), and how
# many times the median spread of its neighbours a guard's slice must be
SLICE = 0.12
FACTOR = 1.5
BAND_SLICES = 3  # slices each side a guard is compared with
MIN_SLICES = 2  # of them, each side, that must hold enough points to count
MIN_POINTS = 3  # points a slice needs for its spread to count
START = 0.1  # share of the length past the part's end before which no guard is looked for


def slice_spreads(along: np.ndarray, across: np.ndarray, length: float) -> np.ndarray:
    """The standard deviation of ``across`` in each slice of ``length`` along ``along`` (from
    its lowest value; ``model.geometry.profile_step.slice_stds`` over the sorted points), NaN
    where a slice holds fewer than ``MIN_POINTS`` points."""
    order = np.argsort(along, kind="stable")
    heights = along[order] - along.min()
    edges = np.arange(int(heights[-1] // length) + 2) * length
    bounds = np.searchsorted(heights, edges, "left")
    starts, stops = bounds[:-1], bounds[1:]
    held = stops - starts >= MIN_POINTS
    spread = np.full(len(starts), np.nan)
    spread[held] = slice_stds(across[order], starts[held], stops[held])
    return spread


def guard_slice(spreads: np.ndarray, first: int, last: int, factor: float) -> int | None:
    """Of the slices ``first`` to ``last``, the widest whose spread is ``factor`` times or more
    the median of the ``BAND_SLICES`` slices on each side (at least ``MIN_SLICES`` counted each
    side); None where none is."""
    best, widest = None, 0.0
    for j in range(max(first, 0), min(last, len(spreads) - 1) + 1):
        if np.isnan(spreads[j]):
            continue
        left, right = spreads[max(0, j - BAND_SLICES) : j], spreads[j + 1 : j + 1 + BAND_SLICES]
        left, right = left[~np.isnan(left)], right[~np.isnan(right)]
        if len(left) < MIN_SLICES or len(right) < MIN_SLICES:
            continue
        if spreads[j] >= factor * max(np.median(left), np.median(right)) and spreads[j] > widest:
            best, widest = j, float(spreads[j])
    return best


def guard_start(along: np.ndarray, across: np.ndarray, low: float, guard: int, length: float) -> float:
    """Where the guard in slice ``guard`` begins: the lowest place, in that slice or the one
    before it, of a point that stands out of the handle's cross-section (``across`` beyond the
    5th-95th percentile range of the slices before those two, widened by a quarter of that
    range), so that the cut does not depend on where a slice happens to start; the slice's start
    where the handle's slices hold too few points or nothing stands out."""
    start = low + guard * length
    handle = (along >= start - BAND_SLICES * length) & (along < start - length)
    if handle.sum() < MIN_POINTS:
        return start
    lo, hi = np.quantile(across[handle], [0.05, 0.95])
    margin = 0.25 * (hi - lo)
    near = (along >= start - length) & (along < start + length)
    out = near & ((across < lo - margin) | (across > hi + margin))
    return float(along[out].min()) if out.any() else start


@dataclass(frozen=True)
class GuardStep(EndSegment):
    """The classes (names) whose graspable part is cut back to the handle's side of a guard, the
    slice length (``slice``) and how many times its neighbours' spread the guard's slice must be
    (``factor``). It takes ``EndSegment``'s class list and parsing, under its own ``CARD_KEY``."""

    slice: float = SLICE
    factor: float = FACTOR
    CARD_KEY: ClassVar[str] = "guard_step"

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (self.slice > 0 and self.factor > 1):
            raise ValueError(f"guard step slice must be positive and factor over 1, got {self.slice} and {self.factor}")

    def apply(self, probabilities: np.ndarray, points: np.ndarray, class_id: int) -> np.ndarray:
        """(N,) graspable probabilities of one cloud's (N, 3) network-frame points (unit sphere),
        the part ended where a guard wholly before the network's cut begins; unchanged for other
        classes, where nothing or everything is called graspable, and where no guard is."""
        graspable = self.part(probabilities, class_id)
        if graspable is None:
            return probabilities
        along = from_part_end(points, graspable)  # the part's end is the low end
        centred = np.asarray(points, dtype=np.float64) - points.mean(axis=0)
        across = centred @ np.linalg.eigh(np.cov(centred.T))[1][:, -2]
        count = int(graspable.sum())
        low = along.min()
        cut = np.partition(along, count - 1)[count - 1]  # the network's: its count from the end
        first = int(np.ceil(START * np.ptp(along) / self.slice))
        last = int(np.floor((cut - low) / self.slice))
        guard = guard_slice(slice_spreads(along, across, self.slice), first, last, self.factor)
        if guard is None or low + (guard + 1) * self.slice > cut:  # the network stops at the guard
            return probabilities
        return relabel(probabilities, along < guard_start(along, across, low, guard, self.slice))

    def as_card(self) -> dict:
        return {"classes": list(self.classes), "slice": self.slice, "factor": self.factor}
