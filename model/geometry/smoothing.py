"""Smoothing the graspable probability along the mesh, after the network.

Neighbouring surface points nearly always share a part, so a point whose probability disagrees
with its mesh neighbours is more often wrong than right: blending each point's probability with
the mean over its first k mesh neighbours, ``p <- (1 - blend) p + blend mean(p[neighbours])``,
flips isolated mistakes. It reuses the transform block's neighbourhood, so it costs no search and
well under a millisecond. The rule served is chosen on the validation split by
``bench/postprocess.py`` and recorded in the weights card (``postprocess.smoothing``); weights
whose card has none are served as the network gives them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MeshSmoothing:
    """One smoothing rule: the first ``k`` mesh neighbours, weight ``blend`` on their mean, ``rounds`` times."""

    k: int
    blend: float
    rounds: int = 1

    def __post_init__(self) -> None:
        if self.k < 1 or self.rounds < 1 or not 0.0 <= self.blend <= 1.0:
            raise ValueError(f"smoothing needs k >= 1, rounds >= 1 and blend in [0, 1], got {self}")

    def apply(self, probabilities: np.ndarray, neighbours: np.ndarray) -> np.ndarray:
        """(S, N) probabilities and (S, N, >= k) neighbour indices, or (N,) and (N, >= k), smoothed;
        blended in float64, returned in the input's float type."""
        dtype = np.asarray(probabilities).dtype
        probs, nbr = np.asarray(probabilities, dtype=np.float64), np.asarray(neighbours)
        single = probs.ndim == 1
        if single:
            probs, nbr = probs[None], nbr[None]
        if nbr.shape[-1] < self.k:
            raise ValueError(f"smoothing over {self.k} neighbours needs at least that many, got {nbr.shape[-1]}")
        s, n = probs.shape
        idx = nbr[:, :, : self.k].reshape(s, n * self.k)
        for _ in range(self.rounds):
            probs = (1 - self.blend) * probs + self.blend * np.take_along_axis(probs, idx, axis=1).reshape(s, n, self.k).mean(axis=2)
        return (probs[0] if single else probs).astype(dtype)

    def as_card(self) -> dict:
        return {"k": self.k, "blend": self.blend, "rounds": self.rounds}

    def spec(self) -> str:
        """The rule as ``K,BLEND,ROUNDS``, the form ``parse`` reads (export's ``--smoothing``)."""
        return f"{self.k},{self.blend:g},{self.rounds}"

    @classmethod
    def parse(cls, text: str) -> MeshSmoothing:
        """A rule from ``K,BLEND,ROUNDS`` such as ``20,0.7,1``; ValueError names what is wrong."""
        parts = text.split(",")
        if len(parts) != 3:
            raise ValueError(f"a rule is three comma-separated values, got {len(parts)}")
        k, blend, rounds = parts
        return cls(int(k), float(blend), int(rounds))

    def tag(self) -> str:
        """A short name for file names and tables."""
        return f"k{self.k}_a{self.blend:g}_r{self.rounds}"

    @classmethod
    def from_card(cls, card: dict) -> MeshSmoothing | None:
        """The rule a card records, or None for weights served as the network gives them."""
        rule = card.get("postprocess", {}).get("smoothing")
        return None if rule is None else cls(int(rule["k"]), float(rule["blend"]), int(rule.get("rounds", 1)))


# The rule that scored best on validation for the shipped weights (docs/postprocess.md); export
# records it in the card unless told otherwise.
SERVED_SMOOTHING = MeshSmoothing(k=20, blend=0.7, rounds=1)
