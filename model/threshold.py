"""Where each class's graspable decision falls: a per-class shift of the network's logit.

Why: the network learnt from generated objects, and on validation clouds sent as clients send
them (one camera's view, a voxel map) it under-calls some graspable parts, a mug's handle most
(``docs/postprocess.md``). Adding a class's offset to the graspable logit, before the smoothing
and the 0.5 threshold, moves where that class's decision falls without touching the network. The
offsets are chosen on validation by ``bench/postprocess.py`` (the clean split, its objects as
single views and as voxel maps, with the card's smoothing after the shift, as served) and
recorded in the weights card (``postprocess.logit_shift.offsets``: class name to offset); weights
whose card has none are served as the network gives them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.special import expit, logit

from model.classes import CLASSES, parse_class_values, require_class_names


@dataclass(frozen=True)
class LogitShift:
    """Offsets added to the graspable logit, by class name; classes not named keep 0."""

    offsets: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        require_class_names(self.offsets, "logit shift")

    def offset(self, class_id: int) -> float:
        return self.offsets.get(CLASSES[class_id].name, 0.0)

    def apply(self, probabilities: np.ndarray, class_id: int) -> np.ndarray:
        """Graspable probabilities of one class's cloud(s), shifted; in the input's float type."""
        offset = self.offset(class_id)
        if offset == 0.0:
            return probabilities
        probs = np.clip(np.asarray(probabilities, dtype=np.float64), 1e-12, 1 - 1e-12)
        return expit(logit(probs) + offset).astype(np.asarray(probabilities).dtype)

    def as_card(self) -> dict[str, float]:
        return {name: float(value) for name, value in self.offsets.items() if value != 0.0}

    def spec(self) -> str:
        """The shifts as ``NAME=OFFSET,...``, the form ``parse`` reads (export's ``--logit-shift``)."""
        return ",".join(f"{name}={value:g}" for name, value in self.as_card().items())

    @classmethod
    def parse(cls, text: str) -> LogitShift:
        """Shifts from ``mug=1,bottle=0.5`` (names or ids); ValueError names what is wrong."""
        return cls(parse_class_values(text, "OFFSET"))

    @classmethod
    def from_card(cls, card: dict) -> LogitShift | None:
        """The shifts a card records, or None when it records none."""
        offsets = (card.get("postprocess", {}).get("logit_shift") or {}).get("offsets")
        return cls({k: float(v) for k, v in offsets.items()}) if offsets else None
