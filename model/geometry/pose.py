"""The up axis of a cloud in an unknown pose, for clients that cannot give a z-up frame.

The network is trained z-up (with small tilts), so a cloud in an arbitrary pose must be turned
upright first. The up axis of the generator's objects, and of real ones, lies along one of the
cloud's principal axes (a bottle's long axis, a knife's thinnest one), so the six signed
principal axes are the candidates. The network labels the cloud once per candidate, on one shared
neighbourhood, and the candidate is chosen by how confident those labels are, weighed against how often each
principal axis is the up axis for the class in the training split. Everything here is a function
of the cloud's shape, not its pose, so the answer does not depend on how the cloud was turned.

A principal axis is only near the up axis: a mug's handle tilts its principal axes off it, and a
mug turned upright along one keeps that tilt. A mug's body is a surface of revolution, whose
side normals are all square to its axis, so for the classes the card names the direction least
present in the surface normals is the up axis itself (``body_axis``), and the two ways along it
are the only candidates, when the normals single it out clearly enough.

A z-up cloud keeps its up, but for the classes the card lays flat (``LieFlatRule``): a knife
rests on its flat side, and one sent standing on its edge is turned onto it first.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from model.classes import CLASSES, NUM_CLASSES, parse_class_names, parse_class_values, require_class_names
from model.geometry.normalize import to_network_frame
from model.geometry.surface_graph import plane_normals

CANDIDATES = 6
# Weight of the labels' mean log-confidence against the log prior of the principal axis, written
# into the card at export; chosen on the validation split in random SO(3) poses (bench/pose.py
# prints the sweep, docs/pose.md records it). The served value is the card's.
LIKELIHOOD_WEIGHT = 300.0
# Neighbours each surface normal is fitted to (body_axis): 40 of the network's 2,048 points smooth
# a voxel map's steps; and the largest ratio of the normal scatter's two least eigenvalues at
# which the body axis is trusted. Both chosen on validation and real mugs (bench/pose.py).
BODY_AXIS_NEIGHBOURS = 40
BODY_AXIS_MAX_RATIO = 0.75
# How far past the training split's graspable-share range a candidate may fall and still count as
# inside (a share of each end: the least share times 1 - slack, the greatest times 1 + slack): the
# range is the least and greatest of 140 training objects, and an unseen headband or handle falls
# just outside it often enough. Chosen on validation and the real objects (bench/pose.py).
SHARE_SLACK = 0.2
# A class that rests on its flat side (a knife) is trained with its thinnest axis up, and the
# network reads one standing on its edge, sent z-up, as it never saw it. Such a cloud is laid
# flat first where its thinnest axis is clearly that (its variance at most LIE_FLAT_MAX_RATIO of
# the next axis's) and at least LIE_FLAT_MIN_TILT_DEG from the up it was sent with. Chosen on
# validation and the real knives (bench/lie_flat.py).
LIE_FLAT_MIN_TILT_DEG = 45.0
LIE_FLAT_MAX_RATIO = 0.3


@dataclass(frozen=True)
class BodyAxisRule:
    """The classes whose up axis is their body's axis of revolution (a mug's), and how clear that
    axis must be to replace the principal-axis candidates (``body_axis``); the card's
    ``pose.body_axis``, export's ``--body-axis``."""

    classes: frozenset[str]
    max_ratio: float = BODY_AXIS_MAX_RATIO
    neighbours: int = BODY_AXIS_NEIGHBOURS

    def __post_init__(self) -> None:
        require_class_names(self.classes, "body axis")
        if not 0.0 < self.max_ratio <= 1.0:
            raise ValueError(f"body-axis max_ratio must be in (0, 1] (1: always), got {self.max_ratio}")
        if self.neighbours < 3:
            raise ValueError(f"body-axis neighbours must be 3 or more to fit a plane, got {self.neighbours}")

    @classmethod
    def parse(cls, text: str) -> BodyAxisRule:
        """``mug`` or ``mug,bottle`` (names or ids), as export's ``--body-axis`` takes it, with
        the chosen ratio and neighbours; an empty text names no class. ValueError names what is
        wrong."""
        return cls(frozenset(parse_class_names(text)))

    @classmethod
    def from_card(cls, section: Mapping | None) -> BodyAxisRule | None:
        """The card's ``pose.body_axis``, or None where it names no class."""
        if not section or not section.get("classes"):
            return None
        return cls(frozenset(section["classes"]), float(section["max_ratio"]), int(section["neighbours"]))

    def as_card(self) -> dict:
        return {"classes": sorted(self.classes), "max_ratio": self.max_ratio, "neighbours": self.neighbours}

    def axis(self, unit: np.ndarray, class_id: int) -> np.ndarray | None:
        """The cloud's body axis for a class this rule names, when it is clear enough; else None."""
        if CLASSES[class_id].name not in self.classes:
            return None
        axis, ratio = body_axis(unit, self.neighbours)
        return axis if ratio <= self.max_ratio else None


@dataclass(frozen=True)
class LieFlatRule:
    """The classes laid flat before the network when sent z-up standing on an edge, how far
    (``min_tilt_deg``) their thinnest axis must be from the up sent, and how clearly thinnest
    (``max_ratio`` of variances) it must be; the card's ``pose.lie_flat``, export's
    ``--lie-flat``."""

    classes: frozenset[str]
    min_tilt_deg: float = LIE_FLAT_MIN_TILT_DEG
    max_ratio: float = LIE_FLAT_MAX_RATIO

    def __post_init__(self) -> None:
        require_class_names(self.classes, "lie-flat")
        if not (0.0 <= self.min_tilt_deg <= 90.0 and 0.0 < self.max_ratio <= 1.0):
            raise ValueError(
                f"lie-flat min_tilt_deg must be in [0, 90] and max_ratio in (0, 1], got {self.min_tilt_deg} and {self.max_ratio}"
            )

    @classmethod
    def parse(cls, text: str) -> LieFlatRule:
        """``knife`` or ``knife,scissors`` (names or ids), as export's ``--lie-flat`` takes it,
        with the chosen tilt and ratio; an empty text names no class. ValueError names what is
        wrong."""
        return cls(frozenset(parse_class_names(text)))

    @classmethod
    def from_card(cls, section: Mapping | None) -> LieFlatRule | None:
        """The card's ``pose.lie_flat``, or None where it names no class."""
        if not section or not section.get("classes"):
            return None
        return cls(frozenset(section["classes"]), float(section["min_tilt_deg"]), float(section["max_ratio"]))

    def as_card(self) -> dict:
        return {"classes": sorted(self.classes), "min_tilt_deg": self.min_tilt_deg, "max_ratio": self.max_ratio}

    def up(self, unit: np.ndarray, class_id: int) -> np.ndarray | None:
        """The up a z-up cloud of a class this rule names is served with, when it stands on an
        edge: its thinnest principal axis, signed towards the sent +z (a yaw leaves that sign
        as it is); None where the rule keeps the sent up."""
        if CLASSES[class_id].name not in self.classes:
            return None
        q = np.asarray(unit, dtype=np.float64)
        q = q - q.mean(axis=0)
        values, vectors = np.linalg.eigh(q.T @ q)
        thin = vectors[:, 0]
        if values[0] > self.max_ratio * values[1] or abs(thin[2]) > np.cos(np.radians(self.min_tilt_deg)):
            return None
        return thin if thin[2] >= 0 else -thin


@dataclass(frozen=True)
class UpPrior:
    """What the training split says about a class's pose and parts: (classes, 3) up-axis counts
    by principal axis, and (classes, 2) least and greatest graspable share (None: not known)."""

    rank_counts: np.ndarray
    share_range: np.ndarray | None = None
    weight: float = LIKELIHOOD_WEIGHT  # the labels' confidence against the prior (choose_up)
    # class name -> its own weight, where one was chosen for the class (bench/pose.py): a knife
    # rests on its flat side, so its prior is nearly certain, while a mug's up axis needs the labels
    class_weights: Mapping[str, float] = field(default_factory=dict)
    # the classes whose up axis is their body's axis of revolution (None: no class)
    body_axis: BodyAxisRule | None = None
    # the classes laid flat when sent z-up standing on an edge (None: no class)
    lie_flat: LieFlatRule | None = None
    # how far past share_range a candidate still counts as inside (SHARE_SLACK; 0: the range itself)
    share_slack: float = 0.0

    def __post_init__(self) -> None:
        check_class_weights(self.class_weights)
        check_share_slack(self.share_slack)

    @classmethod
    def from_card(cls, card: dict, with_share: bool = True) -> UpPrior:
        """The weights card's prior (written by model.export.pose_prior); flat for weights exported
        without it. ``with_share`` (the service's rule) adds the graspable-share ranges, which
        scored higher on validation in random poses than the prior and confidence alone
        (bench/pose.py measures both, docs/pose.md records the figures)."""
        pose = card.get("pose", {})
        counts = pose.get("up_rank_counts", {})
        shares = pose.get("graspable_share_range")
        return cls(
            rank_counts=np.array([counts.get(c.name, [0, 0, 0]) for c in CLASSES], dtype=np.int64),
            share_range=np.array([shares[c.name] for c in CLASSES], dtype=np.float64) if shares and with_share else None,
            weight=float(pose.get("likelihood_weight", LIKELIHOOD_WEIGHT)),
            class_weights={name: float(w) for name, w in (pose.get("class_likelihood_weight") or {}).items()},
            body_axis=BodyAxisRule.from_card(pose.get("body_axis")),
            lie_flat=LieFlatRule.from_card(pose.get("lie_flat")),
            share_slack=float(pose.get("graspable_share_slack", 0.0)),
        )

    def candidates(self, unit: np.ndarray, class_id: int) -> np.ndarray:
        """(C, 3) up candidates for a cloud in the unit sphere: the two ways along its body axis
        for a class the card names, when the axis is clear (``body_axis``); else the six signed
        principal axes (``up_candidates``)."""
        axis = None if self.body_axis is None else self.body_axis.axis(unit, class_id)
        return up_candidates(unit) if axis is None else np.stack([axis, -axis])

    def weight_for(self, class_id: int) -> float:
        """The weight the card serves for a class: its own where it has one, else the default."""
        return float(self.class_weights.get(CLASSES[class_id].name, self.weight))

    def choose(self, probabilities: np.ndarray, class_id: int, weight: float | None = None) -> int:
        """The candidate kept for a class; ``weight`` overrides the card's (a sweep's).
        ``probabilities`` has a row per candidate (``candidates``): the six principal axes
        weigh the class's prior; the two ways along a body axis have none, since the training
        split says nothing about which way up an unseen mug lies."""
        weight = self.weight_for(class_id) if weight is None else weight
        counts = self.rank_counts[class_id] if len(probabilities) == CANDIDATES else np.zeros(len(probabilities) // 2)
        return choose_up(probabilities, counts, weight, self.share_bounds(class_id))

    def share_bounds(self, class_id: int) -> tuple[float, float] | None:
        """The graspable share a class's candidate may have and count as inside (None: no rule):
        the training range, widened by ``share_slack`` at each end."""
        if self.share_range is None:
            return None
        low, high = (float(v) for v in self.share_range[class_id])
        return low * (1.0 - self.share_slack), min(1.0, high * (1.0 + self.share_slack))


def check_class_weights(weights: Mapping[str, float]) -> None:
    """Refuse per-class up-axis weights for classes that do not exist, or below 0 (0 is the prior
    alone); the ValueError names what is wrong."""
    require_class_names(weights, "up-axis weight")
    if any(w < 0 for w in weights.values()):
        raise ValueError(f"up-axis weights must be 0 or more, got {dict(weights)}")


def check_share_slack(slack: float) -> None:
    """Refuse a share slack outside [0, 1): at 1 or more the least share would be 0 or below."""
    if not 0.0 <= slack < 1.0:
        raise ValueError(f"the graspable-share slack must be in [0, 1), got {slack}")


def parse_class_weights(text: str) -> dict[str, float]:
    """Per-class up-axis weights from ``knife=0,mug=100`` (names or ids), the form export's
    ``--pose-weights`` takes; ValueError names what is wrong."""
    weights = parse_class_values(text, "WEIGHT")
    check_class_weights(weights)
    return weights


def principal_axes(points: np.ndarray) -> np.ndarray:
    """(3, 3): rows are the principal axes by ascending variance, each signed so the cloud's
    third moment along it is positive, so a candidate's index means the same on every cloud."""
    q = np.asarray(points, dtype=np.float64)
    q = q - q.mean(axis=0)
    _, vecs = np.linalg.eigh(q.T @ q)
    axes = vecs.T.copy()
    for i, axis in enumerate(axes):
        if np.mean((q @ axis) ** 3) < 0:
            axes[i] = -axis
    return axes


def up_candidates(points: np.ndarray) -> np.ndarray:
    """(6, 3) unit vectors: candidate ``2 * rank + s`` is principal axis ``rank``, negated if s = 1."""
    axes = principal_axes(points)
    return np.stack([sign * axis for axis in axes for sign in (1.0, -1.0)])


def rotation_to_z(up: np.ndarray) -> np.ndarray:
    """A proper rotation taking the unit vector ``up`` to +z (yaw is fixed later by the frame)."""
    return Rotation.align_vectors([[0.0, 0.0, 1.0]], [np.asarray(up, dtype=np.float64)])[0].as_matrix()


def body_axis(points: np.ndarray, k: int = BODY_AXIS_NEIGHBOURS) -> tuple[np.ndarray, float]:
    """The unit direction least present in the cloud's surface normals, and how clearly: the
    ratio of the two least eigenvalues of the normals' scatter (0 for a bare cylinder's side, 1
    where no direction stands out, as on a sphere or a cube).

    On a surface of revolution every side normal is square to the axis, so the axis is the
    direction the normals avoid; a mug's bottom and handle only blur it. The normals are local
    plane fits (``model.geometry.surface_graph.plane_normals``), whose signs do not matter here.
    """
    q = np.ascontiguousarray(points, dtype=np.float64)
    _, near = cKDTree(q).query(q, min(k, len(q)))
    normals = plane_normals(q, np.ascontiguousarray(near, dtype=np.int64))
    values, vectors = np.linalg.eigh(normals.T @ normals)
    return vectors[:, 0], float(values[0] / max(values[1], 1e-12))


def candidate_frames(unit: np.ndarray, ups: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """For a cloud in the unit sphere: (C, N, 3) float32 network inputs, one per up candidate,
    each turned upright and to the canonical yaw, and the (C, 3) candidates themselves (``ups``,
    or by default the six of ``up_candidates``)."""
    ups = up_candidates(unit) if ups is None else np.asarray(ups, dtype=np.float64)
    frames = np.stack([to_network_frame(unit @ rotation_to_z(u).T) for u in ups])
    return frames, ups


def up_rank_counts(clouds: Iterable[np.ndarray], class_ids: Iterable[int]) -> np.ndarray:
    """(classes, 3): per class, how many z-up clouds have +-z nearest each principal axis.

    This is the prior the choice weighs: mugs are up along their longest axis about 3 times in
    4, knives and scissors always along their thinnest one.
    """
    counts = np.zeros((NUM_CLASSES, 3), dtype=np.int64)
    for cloud, c in zip(clouds, class_ids, strict=True):
        counts[int(c), int(np.argmax(np.abs(principal_axes(cloud)[:, 2])))] += 1
    return counts


def choose_up(
    probabilities: np.ndarray,
    rank_counts: np.ndarray,
    weight: float = LIKELIHOOD_WEIGHT,
    share_range: tuple[float, float] | None = None,
) -> int:
    """The candidate (0..5) whose labels are most believable: log prior of its principal axis
    (counts smoothed by one) plus ``weight`` times the mean log-probability of the labels given.

    ``probabilities`` is (6, N), the graspable probability under each candidate. With
    ``share_range`` (the class's least and greatest graspable share in training), candidates
    whose labels fall outside it are passed over while any candidate falls inside. That catches a
    mug on its side labelled "all body" with confidence, or a knife turned so that most of it
    looks like handle; the service uses it (``UpPrior.from_card``).
    """
    p = np.clip(np.asarray(probabilities, dtype=np.float64), 1e-7, 1 - 1e-7)
    confidence = np.log(np.maximum(p, 1.0 - p)).mean(axis=1)
    counts = np.asarray(rank_counts, dtype=np.float64) + 1.0
    score = np.repeat(np.log(counts / counts.sum()), 2) + weight * confidence
    if share_range is not None:
        share = (p > 0.5).mean(axis=1)
        inside = (share >= share_range[0]) & (share <= share_range[1])
        if inside.any():
            score = np.where(inside, score, -np.inf)
    return int(np.argmax(score))
