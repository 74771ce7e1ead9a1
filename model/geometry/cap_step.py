"""A cap's boundary moved to where the object's radius steps out.

Why: a bottle's cap sits on its neck and is wider than it, so along the bottle's height the radius
widens where the cap begins. The network finds the cap but places its lower edge a few
millimetres off, up or down, because at 2,048 points a 2-3 mm step on a narrow neck spans a few
neighbourhoods. Keeping the network's decisions (which end of the up axis: the one nearer its
graspable points; roughly where: its cut) and moving the cut, within ``window`` of the
network's, to the point's height where the median radius over ``band`` above it exceeds the
median over ``band`` below it by the most puts the edge on the geometry. The radius is measured
from an axis fitted as a circle to the points near the cut, so that one camera's view of half
the neck finds its centre too. Which classes take it, and its window and band, are chosen on validation by
``bench/cap_step.py`` and recorded in the weights card (``postprocess.cap_step``); weights whose
card names none are served without it.

It reads the network frame's z as the object's up axis (what the service's frames are: the
client's up for ``orientation=up``, the chosen one for ``any``) and distances in the plane
across it, so the labels do not depend on the units, offset or yaw the cloud was sent in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from model.geometry.end_segment import relabel
from model.geometry.profile_step import MIN_POINTS, ProfileStep, slice_medians, step_edge

# ``bench/cap_step.py``'s choice on validation, in the unit sphere's units (radius 1)
WINDOW = 0.12
BAND = 0.04


def circle_centre(xy: np.ndarray) -> np.ndarray:
    """The centre of the circle fitted to (M, 2) points by linear least squares (Kasa's fit): it
    needs only part of the circle, as one camera sees of a neck, where the points' mean would be
    pulled towards the camera. The points' mean where the fit is degenerate (a line)."""
    design = np.column_stack([2.0 * xy, np.ones(len(xy))])
    solution, _, rank, _ = np.linalg.lstsq(design, (xy**2).sum(axis=1), rcond=None)
    return solution[:2] if rank == 3 and np.all(np.isfinite(solution)) else xy.mean(axis=0)


@dataclass(frozen=True)
class CapStep(ProfileStep):
    """The classes (names) whose graspable part's edge is moved to the radius step, and how far
    (``window``) and over what height each side (``band``) the step is looked for. It takes
    ``ProfileStep``'s check and card and ``EndSegment``'s parsing, under its own ``CARD_KEY``."""

    window: float = WINDOW
    band: float = BAND
    CARD_KEY: ClassVar[str] = "cap_step"

    def apply(self, probabilities: np.ndarray, points: np.ndarray, class_id: int) -> np.ndarray:
        """(N,) graspable probabilities of one cloud's (N, 3) network-frame points (z up, unit
        sphere), the part re-drawn above the cut at the step; unchanged for other classes, where
        nothing or everything is called graspable, and where too few points lie near the cut."""
        graspable = self.part(probabilities, class_id)
        if graspable is None:
            return probabilities
        count = int(graspable.sum())
        points = np.asarray(points, dtype=np.float64)
        along = points[:, 2] - points[:, 2].mean()
        if along[graspable].mean() < 0:  # measure from the end the part is nearer
            along = -along
        cut = -np.partition(-along, count - 1)[count - 1]  # the network's: its count from the end
        near = np.abs(along - cut) < self.window
        if near.sum() < 2 * MIN_POINTS:
            return probabilities
        radial = np.linalg.norm(points[:, :2] - circle_centre(points[near, :2]), axis=1)
        edge = step_edge(along, radial, cut, self.window, self.band, slice_medians)
        if edge is None:  # nowhere wider above than below: no step to move to
            return probabilities
        return relabel(probabilities, along >= edge)
