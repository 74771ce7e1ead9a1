"""A handle's boundary moved to where the object narrows.

Why: a knife's handle is narrower than its blade (the blade is taller than the handle is
thick), so along the knife the spread across it changes where the handle begins. The network
finds the handle but places its edge off, the more so on coarse or sparse knives. Keeping the
network's decisions (which end of the principal axis: the one nearer its graspable points; roughly
where: its cut, as many points as it called graspable) and moving the cut, within ``window`` of the
network's, to the point's height where the spread along the second principal axis (the blade's
height) over ``band`` on the part's side falls below that over ``band`` on the other side by the
most puts the edge on the geometry. Which classes take it, and its window and band, are chosen by
``bench/width_step.py`` and recorded in the weights card (``postprocess.width_step``); weights
whose card names none are served without it.

It reads the principal axes and distances only, and its window and band in the network frame's
unit sphere, so the labels do not depend on the units, offset or yaw the cloud was sent in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from model.geometry.end_segment import relabel
from model.geometry.profile_step import ProfileStep, slice_stds, step_edge

# ``bench/width_step.py``'s choice, in the unit sphere's units (radius 1)
WINDOW = 0.12
BAND = 0.09


def _narrowing(values: np.ndarray, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """Minus the spread of each slice: a step in it is where the part's side is narrower."""
    return -slice_stds(values, starts, stops)


@dataclass(frozen=True)
class WidthStep(ProfileStep):
    """The classes (names) whose graspable part's edge is moved to where the object narrows, and
    how far (``window``) and over what length each side (``band``) the step is looked for. It takes
    ``ProfileStep``'s check and card and ``EndSegment``'s parsing, under its own ``CARD_KEY``."""

    window: float = WINDOW
    band: float = BAND
    CARD_KEY: ClassVar[str] = "width_step"

    def apply(self, probabilities: np.ndarray, points: np.ndarray, class_id: int) -> np.ndarray:
        """(N,) graspable probabilities of one cloud's (N, 3) network-frame points (unit sphere),
        the part re-drawn from its end to the step; unchanged for other classes, where nothing or
        everything is called graspable, and where nowhere is the part's side narrower."""
        graspable = self.part(probabilities, class_id)
        if graspable is None:
            return probabilities
        count = int(graspable.sum())
        centred = np.asarray(points, dtype=np.float64) - points.mean(axis=0)
        axes = np.linalg.eigh(np.cov(centred.T))[1]
        along, across = centred @ axes[:, -1], centred @ axes[:, -2]
        if along[graspable].mean() < 0:  # measure from the end the part is nearer
            along = -along
        cut = -np.partition(-along, count - 1)[count - 1]  # the network's: its count from the end
        edge = step_edge(along, across, cut, self.window, self.band, _narrowing)
        if edge is None:
            return probabilities
        return relabel(probabilities, along >= edge)
