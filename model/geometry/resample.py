"""Deterministic resampling to the network's point count and carrying labels back.

Uploads have any size; the network wants 2,048 points. A uniform random subset (fixed seed)
keeps the upload's density, as the area-uniform training samples have, and makes the same
upload give the same answer. A received point that was sampled keeps its own label (a smaller
upload is sampled whole, then filled up); any other takes its nearest sampled point's label.

A smaller upload is filled up to the count either by repeats of its points or by points
interpolated between a point and one of its nearest neighbours. Repeats leave the network's
k-nearest neighbourhoods mostly copies of one point (a 200-point knife sent as 2,048 has ten
copies of each), so its edge features see almost no shape; interpolated points lie on the
surface the upload samples, as a denser scan's would. The weights card says which (``upsample``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np
from scipy.spatial import cKDTree

from model.classes import CLASSES, parse_class_values, require_class_names

RESAMPLE_SEED = 20_480
Upsample = Literal["repeat", "interpolate"]
UPSAMPLE_METHODS: tuple[str, ...] = get_args(Upsample)
# an interpolated point lies between its source point and one of the source's nearest neighbours,
# at most half-way, so that it is nearer the point it was drawn from and takes that point's label
INTERPOLATE_NEIGHBOURS = 8
INTERPOLATE_REACH = 0.5
_TIE_DECIMALS = 9  # neighbour distances equal to this many digits (of the cloud's size) are ties


def resample_indices(count: int, target: int, seed: int = RESAMPLE_SEED) -> np.ndarray:
    """Indices into the upload: a subset when it has more points, all plus repeats when fewer."""
    rng = np.random.default_rng(seed)
    if count >= target:
        return np.sort(rng.choice(count, size=target, replace=False))
    extra = rng.choice(count, size=target - count, replace=True)
    return np.concatenate([np.arange(count), np.sort(extra)])


def resample(points: np.ndarray, target: int, upsample: str = "repeat", seed: int = RESAMPLE_SEED) -> tuple[np.ndarray, np.ndarray]:
    """``target`` points for the network and, per point, the index of the upload point it is or
    was drawn from (its label's source). The upload's own points come first when it has fewer
    than ``target``; ``upsample`` ("repeat" or "interpolate") says what fills the rest."""
    if upsample not in UPSAMPLE_METHODS:
        raise ValueError(f"upsample {upsample!r}: choose from {UPSAMPLE_METHODS}")
    source = resample_indices(len(points), target, seed)
    if len(points) >= target or upsample == "repeat":
        return points[source], source
    extra = interpolated(points, source[len(points) :], np.random.default_rng([seed, len(points)]))
    return np.vstack([points, extra]), source


def nearest_neighbours(points: np.ndarray, k: int, rows: np.ndarray | None = None) -> np.ndarray:
    """(R, k) indices of the k nearest other points of each of ``rows`` (default: every point),
    ties broken by index.

    The k-d tree breaks ties between equally distant points by its own layout, which depends on
    the frame the cloud was sent in; a voxel map's centres tie often. Ranking by (distance to
    ``_TIE_DECIMALS`` digits, index) gives the same neighbours in metres or millimetres, moved
    or turned."""
    n = len(points)
    rows = np.arange(n) if rows is None else np.asarray(rows)
    pool = min(n, 4 * k + 1)
    scale = float(np.linalg.norm(np.ptp(points, axis=0))) or 1.0
    tree = cKDTree(points)
    distance, index = tree.query(points[rows], k=pool)
    key = np.round(distance / scale, _TIE_DECIMALS)
    last = key[:, -1].copy()
    key[index == rows[:, None]] = np.inf  # a point is not its own neighbour
    order = np.lexsort((index, key), axis=-1)
    key, index = np.take_along_axis(key, order, -1), np.take_along_axis(index, order, -1)
    # where the k-th distance ties the pool's last, the pool may have cut a tie group: widen it
    for row in np.flatnonzero((key[:, k - 1] >= last) & (pool < n)):
        centre = points[rows[row]]
        near = np.array(tree.query_ball_point(centre, distance[row].max() * (1 + 1e-6)))
        d = np.round(np.linalg.norm(points[near] - centre, axis=1) / scale, _TIE_DECIMALS)
        d[near == rows[row]] = np.inf
        index[row, :k] = near[np.lexsort((near, d))[:k]]
    return index[:, :k]


def interpolated(points: np.ndarray, sources: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One point per entry of ``sources``: between that upload point and one of its
    ``INTERPOLATE_NEIGHBOURS`` nearest, a random share of at most ``INTERPOLATE_REACH`` of the way."""
    if len(points) < 2:
        return points[sources]
    k = min(INTERPOLATE_NEIGHBOURS, len(points) - 1)
    drawn, row = np.unique(sources, return_inverse=True)
    partner = nearest_neighbours(points, k, drawn)[row, rng.integers(0, k, len(sources))]
    share = rng.uniform(0.0, INTERPOLATE_REACH, (len(sources), 1))
    return points[sources] + share * (points[partner] - points[sources])


def nearest_sampled(points: np.ndarray, sampled: np.ndarray) -> np.ndarray:
    """For every received point, the index of the nearest sampled point."""
    _, idx = cKDTree(sampled).query(points, k=1)
    return np.asarray(idx, dtype=np.int64)


# the most fills a class may average: each is one more neighbourhood and forward pass
MAX_FILLS = 8


@dataclass(frozen=True)
class Fills:
    """Per class, how many fills of an upload with fewer points than the network's are served and
    their labels' probabilities averaged (the card's ``fills``, export's ``--fills``).

    Why: a small upload (a voxel map, a sparse CAD sample, one camera's view) is filled up by
    random interpolated points, and the labels of its own points move with the draw. Averaging
    several draws' answers (each with its own neighbourhood and the card's rules) cancels part of
    that noise. Classes the card does not name get one fill; ``bench/fills.py`` chose them on
    validation. An upload of the network's count or more keeps one draw
    (``model.inference.Segmenter.fill_count``): its fixed-seed subset is another kind of
    randomness, which ``bench/fills.py`` does not measure."""

    counts: Mapping[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        require_class_names(self.counts, "fills")
        for name, count in self.counts.items():
            if not (isinstance(count, int) and 1 <= count <= MAX_FILLS):
                raise ValueError(f"fills for {name}: give a whole number 1 to {MAX_FILLS}, got {count!r}")

    def count(self, class_id: int) -> int:
        """Fills a small upload of class ``class_id`` gets (1 where the card names none)."""
        return self.counts.get(CLASSES[class_id].name, 1)

    def as_card(self) -> dict[str, int]:
        return dict(sorted(self.counts.items()))

    @classmethod
    def parse(cls, text: str) -> Fills:
        """``mug=4,bottle=4`` (names or ids), as export's ``--fills`` takes it; ValueError says
        what is wrong."""
        values = parse_class_values(text, "<fills>")
        if any(not float(v).is_integer() for v in values.values()):
            raise ValueError(f"fills must be whole numbers, got {values}")
        return cls({name: int(v) for name, v in values.items()})

    @classmethod
    def from_card(cls, card: Mapping) -> Fills | None:
        """The rule a card records, or None where it names no class (one fill for all)."""
        section = card.get("fills")
        return cls(dict(section["counts"])) if section and section.get("counts") else None
