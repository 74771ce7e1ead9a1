"""A class's end segment moved to the other end where the network is unsure and that end is blunter.

Why: on a coarse or sparse knife the two ends look alike to the network, and it puts the handle
on the blade's end of some real knives (``docs/results.md``, end accuracy). Where it is wrong
it is mostly unsure: its graspable probability over the last ``tail`` of the length at its end
is not much higher than at the other end. The knife's own shape then tells the ends apart: a
blade narrows to its tip and is thin, a handle ends blunt, so the handle's last stretch of the
length holds more of the cloud's points, whether they were sampled from a surface or are the
centres of a voxel map. The rule keeps the network's end where it is sure by ``margin`` or
more, or where the other end holds no more than ``ratio`` times as many points (a coarse voxel
map's ends differ by a few cells either way); otherwise it draws the part (as many points as
the network called graspable) from the other end. Which classes take it, and its margin, tail
and ratio, are chosen by ``bench/end_rules.py`` (``docs/end_check.md``) and recorded in the
weights card (``postprocess.end_check``); weights whose card names none are served without it.

Like the end segment it reads distances and the principal axis only, so the labels do not
depend on the units, offset or yaw the cloud was sent in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from model.geometry.end_segment import EndSegment, from_part_end, relabel

# ``bench/end_rules.py``'s choice: probability, share of the length along the principal axis,
# and how many times the part's end's points the other end must hold
MARGIN = 0.75
TAIL = 0.05
RATIO = 2.0


@dataclass(frozen=True)
class EndCheck(EndSegment):
    """The classes (names) whose graspable end is checked against the object's blunter end, how
    much surer (``margin``, in mean probability) the network must be of its end to keep it
    regardless, how much of the length (``tail``) each end's comparison covers, and how many
    times its end's points the other end must hold (``ratio``) to take the part. It takes
    ``EndSegment``'s class list, parsing and card round trip, under its own ``CARD_KEY``."""

    margin: float = MARGIN
    tail: float = TAIL
    ratio: float = RATIO
    CARD_KEY: ClassVar[str] = "end_check"

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (0.0 <= self.margin <= 1.0 and 0.0 < self.tail < 0.5 and self.ratio >= 1.0):
            raise ValueError(
                f"end check margin must be in [0, 1], tail in (0, 0.5) and ratio 1 or more, got {self.margin}, {self.tail} and {self.ratio}"
            )

    def apply(self, probabilities: np.ndarray, points: np.ndarray, class_id: int) -> np.ndarray:
        """(N,) graspable probabilities of one cloud's (N, 3) points, the part drawn from the other
        end where the network is unsure of its own and the other end holds more than ``ratio``
        times as many points; unchanged otherwise, for other classes and where nothing or
        everything is called graspable."""
        graspable = self.part(probabilities, class_id)
        if graspable is None:
            return probabilities
        count = int(graspable.sum())
        along = from_part_end(points, graspable)
        low, high = along.min(), along.max()
        own, other = along <= low + self.tail * (high - low), along >= high - self.tail * (high - low)
        sure = probabilities[own].mean() - probabilities[other].mean() >= self.margin
        if sure or other.sum() <= self.ratio * own.sum():
            return probabilities
        return relabel(probabilities, along >= -np.partition(-along, count - 1)[count - 1])

    def as_card(self) -> dict:
        return {"classes": list(self.classes), "margin": self.margin, "tail": self.tail, "ratio": self.ratio}
