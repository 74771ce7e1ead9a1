"""Where a graspable part's edge goes: the height at which a profile of the object steps most.

Why: a bottle's cap is wider than its neck and a knife's handle narrower than its blade, so
along the object the part's edge is where a cross-section measure changes most, while the
network finds the part but places its edge a little off. The rules built on this
(``model.geometry.cap_step``, ``model.geometry.width_step``) keep the network's end and its cut
and move the cut, within a window, to that step; this module is the search they share.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from model.geometry.end_segment import EndSegment

MIN_POINTS = 3  # points each side of a cut needs for its statistic to count

# a statistic of each slice ``values[start:stop]`` of sorted values, all slices in one call
SliceStatistic = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def slice_medians(values: np.ndarray, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """The median of each slice ``values[start:stop]``, all in one call: the slices padded with
    NaN to one width and ``np.nanmedian`` along it, which ignores the padding."""
    offsets = np.arange(int((stops - starts).max()))
    index = starts[:, None] + offsets
    inside = index < stops[:, None]
    return np.nanmedian(np.where(inside, values[np.minimum(index, len(values) - 1)], np.nan), axis=1)


def slice_stds(values: np.ndarray, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """The standard deviation of each slice ``values[start:stop]``, from running sums."""
    sums = np.concatenate([[0.0], np.cumsum(values)])
    squares = np.concatenate([[0.0], np.cumsum(values**2)])
    count = stops - starts
    mean = (sums[stops] - sums[starts]) / count
    return np.sqrt(np.maximum((squares[stops] - squares[starts]) / count - mean**2, 0.0))


def step_edge(along: np.ndarray, values: np.ndarray, cut: float, window: float, band: float, statistic: SliceStatistic) -> float | None:
    """The height, among the points' ``along`` within ``window`` of ``cut``, where ``statistic``
    of the points' ``values`` over ``band`` above it (the height itself included) exceeds that
    over ``band`` below it by the most; None where it exceeds it nowhere, or where no height has
    ``MIN_POINTS`` each side. A cut at a point's height puts it and those level with it (a
    horizontal face under a cap) above; of equal steps the lowest wins."""
    order = np.argsort(along, kind="stable")
    heights, ordered = along[order], values[order]
    candidates = np.unique(along[np.abs(along - cut) < window])
    starts = np.searchsorted(heights, candidates, "left")
    lows = np.searchsorted(heights, candidates - band, "left")
    highs = np.searchsorted(heights, candidates + band, "right")
    usable = (starts - lows >= MIN_POINTS) & (highs - starts >= MIN_POINTS)
    if not usable.any():
        return None
    steps = np.full(len(candidates), -np.inf)
    steps[usable] = statistic(ordered, starts[usable], highs[usable]) - statistic(ordered, lows[usable], starts[usable])
    best = int(np.argmax(steps))
    return float(candidates[best]) if steps[best] > 0 else None


@dataclass(frozen=True)
class ProfileStep(EndSegment):
    """What the rules that move an end segment's edge to a profile's step share: the classes
    (names), how far from the network's cut (``window``) and over what length each side
    (``band``) the step is looked for, their check and their card. Each rule sets its own
    defaults, ``CARD_KEY`` and ``apply``."""

    window: float = 0.0
    band: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (self.window > 0 and self.band > 0):
            name = self.CARD_KEY.replace("_", " ")
            raise ValueError(f"{name} window and band must be positive, got {self.window} and {self.band}")

    def as_card(self) -> dict:
        return {"classes": list(self.classes), "window": self.window, "band": self.band}
