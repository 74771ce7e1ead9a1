"""A class's graspable part made one segment at one end of the object's long axis.

Why: a knife's handle is always one end of the knife, but the network sometimes marks a stretch
in the middle of a coarse or sparse knife, or bits at both ends. Keeping the network's two
decisions (which end: the one nearer its graspable points; how much: as many points as it called
graspable) and drawing the part as the segment of that end along the cloud's principal axis
drops what no handle looks like. It suits only classes whose graspable part ends the object
along its length (knives); which ones is chosen on validation by ``bench/postprocess.py`` and
recorded in the weights card (``postprocess.end_segment.classes``); weights whose card names
none are served without it.

The principal axis, the part's side and the cut depend on distances only, so the rule gives the
same labels in any frame, unit or yaw the cloud is sent in.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import ClassVar, Self

import numpy as np

from model.classes import CLASSES, parse_class_names, require_class_names

# a point the rule moves across the decision sits this far from 0.5, so that the labels stay
# probability > 0.5 and a client's own threshold on the rounded probabilities agrees with them
MARGIN = 1e-3


def relabel(probabilities: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """``probabilities`` with the points ``inside`` made graspable and the rest not, each moved
    across 0.5 by no more than ``MARGIN``, in their own dtype."""
    out = np.where(inside, np.maximum(probabilities, 0.5 + MARGIN), np.minimum(probabilities, 0.5 - MARGIN))
    return out.astype(np.asarray(probabilities).dtype)


def from_part_end(points: np.ndarray, graspable: np.ndarray) -> np.ndarray:
    """Each of the (N, 3) points' place along the cloud's principal (long) axis, signed so that
    the end the ``graspable`` points are nearer is the low end."""
    centred = np.asarray(points, dtype=np.float64) - points.mean(axis=0)
    along = centred @ np.linalg.eigh(np.cov(centred.T))[1][:, -1]
    return -along if along[graspable].mean() > 0 else along


@dataclass(frozen=True)
class EndSegment:
    """The classes (names) whose graspable part is drawn as one end segment."""

    classes: tuple[str, ...] = ()
    CARD_KEY: ClassVar[str] = "end_segment"  # its section under the card's ``postprocess``

    def __post_init__(self) -> None:
        require_class_names(self.classes, self.CARD_KEY.replace("_", " "))

    def applies(self, class_id: int) -> bool:
        return CLASSES[class_id].name in self.classes

    def part(self, probabilities: np.ndarray, class_id: int) -> np.ndarray | None:
        """The points called graspable, where the rule has a part to re-draw: None for other
        classes and where nothing or everything is called graspable (no end to find)."""
        graspable = probabilities > 0.5
        if not self.applies(class_id) or not graspable.any() or graspable.all():
            return None
        return graspable

    def apply(self, probabilities: np.ndarray, points: np.ndarray, class_id: int) -> np.ndarray:
        """(N,) graspable probabilities of one cloud's (N, 3) points, the part re-drawn as its end
        segment; unchanged for other classes and where nothing is called graspable."""
        graspable = self.part(probabilities, class_id)
        if graspable is None:
            return probabilities
        along = from_part_end(points, graspable)
        count = int(graspable.sum())
        return relabel(probabilities, along <= np.partition(along, count - 1)[count - 1])

    def as_card(self) -> dict[str, list[str]]:
        return {"classes": list(self.classes)}

    @classmethod
    def parse(cls, text: str) -> Self:
        """Classes from ``knife`` or ``knife,3`` (names or ids), the rest at their defaults;
        ValueError names what is wrong."""
        return cls(tuple(parse_class_names(text)))

    @classmethod
    def from_card(cls, card: dict) -> Self | None:
        """The rule a card records under ``CARD_KEY``, or None where it names no class."""
        rule = (card.get("postprocess") or {}).get(cls.CARD_KEY)
        if not rule or not rule.get("classes"):
            return None
        settings = {f.name: rule[f.name] for f in fields(cls) if f.name != "classes" and f.name in rule}
        return cls(tuple(rule["classes"]), **settings)
