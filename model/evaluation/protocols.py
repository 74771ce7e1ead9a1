"""Scores of the served inference path on clouds as clients send them (``model.data.protocols``).

Each object of a split (and, when the folder is there, each real object of ``../shared/realdata``)
is turned into the cloud a client following a protocol would send, deterministically, and
segmented by the same ``Segmenter`` the service runs, in the client's own frame and units. The
table gives mIoU per class and the share of objects whose graspable part is on the right end
(``model.data.protocols.end_correct``).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from model.classes import CLASSES, resolve_class
from model.data.dataset import Split, dense_sample
from model.data.protocols import PROTOCOLS, ClientCloud, client_cloud, end_correct, yaw_rotation
from model.inference import Segmentation, Segmenter
from model.metrics import SegmentationScores, object_iou, summarize

# protocols that need more surface than a stored 2,048-point sample gives draw from the mesh
DENSE_PROTOCOLS = ("single_view", "sparse", "voxel")
PROTOCOL_SEED = 4242


@dataclass(frozen=True)
class LabelledObject:
    """One object to send: its class, a cloud in metres (z up, at rest) with labels, a denser one
    for the protocols that cut or voxelise the surface (the same cloud for real objects), and its
    place in the set it was read from, which seeds the clouds sent for it, so that a bench that
    sends some of a set's objects sends each the cloud the evaluation does (None: its place in
    the list it is sent with)."""

    class_id: int
    points: np.ndarray
    labels: np.ndarray
    dense: np.ndarray
    dense_labels: np.ndarray
    number: int | None = None


@dataclass(frozen=True)
class ProtocolScores:
    scores: SegmentationScores
    end_accuracy: dict[str, float]  # percent per class


def synthetic_objects(split: Split) -> Iterator[LabelledObject]:
    """The split's objects in metres, with a dense sample of each rebuilt from its seed."""
    for i in range(len(split)):
        class_id, seed = int(split.class_ids[i]), int(split.seeds[i])
        dense, dense_labels = dense_sample(class_id, seed)
        metres = split.points[i].astype(np.float64) * float(split.scales[i])
        yield LabelledObject(class_id, metres, split.labels[i], dense, dense_labels, i)


def real_objects(root: Path) -> list[LabelledObject]:
    """The real voxel objects z-up (``model.data.realdata``), in 5 mm cells; empty when absent."""
    from model.data.realdata import UP_AXIS, iter_objects, up_axis

    out = []
    for i, (name, points, labels) in enumerate(iter_objects(root)):
        metres = up_axis(points, UP_AXIS).astype(np.float64) * 0.005
        out.append(LabelledObject(resolve_class(name).id, metres, labels, metres, labels, i))
    return out


def first_objects(objects: Sequence[LabelledObject], per_class: int) -> list[LabelledObject]:
    """The first ``per_class`` objects of each class, in their order (quick looks)."""
    seen: dict[int, int] = {}
    out = []
    for obj in objects:
        seen[obj.class_id] = seen.get(obj.class_id, 0) + 1
        if seen[obj.class_id] <= per_class:
            out.append(obj)
    return out


def sent_objects(
    segmenter: Segmenter,
    objects: Sequence[LabelledObject],
    protocol: str,
    seed: int = PROTOCOL_SEED,
    progress: bool = True,
    views: int = 1,
    fills: int | None = None,
) -> Iterator[tuple[LabelledObject, ClientCloud, Segmentation]]:
    """Each object, the cloud ``protocol`` sends for it (the same cloud for the same ``seed``,
    object and protocol) and the served segmentation (``fills`` None: the card's): what every
    score here is computed from, and what ``bench/`` reads when it looks at objects one by one."""
    index = PROTOCOLS.index(protocol)
    for i, obj in enumerate(tqdm(objects, desc=protocol, unit="object", disable=not progress)):
        rng = np.random.default_rng([seed, index, i if obj.number is None else obj.number])
        base, labels = (obj.dense, obj.dense_labels) if protocol in DENSE_PROTOCOLS else (obj.points, obj.labels)
        cloud = client_cloud(protocol, base, labels, rng)
        yield obj, cloud, segmenter.segment(cloud.points, obj.class_id, cloud.orientation, views=views, fills=fills)


def score_protocol(
    segmenter: Segmenter,
    objects: Sequence[LabelledObject],
    protocol: str,
    seed: int = PROTOCOL_SEED,
    progress: bool = True,
    views: int = 1,
) -> ProtocolScores:
    """Every object sent as ``protocol`` prescribes, segmented by the served path (with
    ``views`` test-time views, as a request's ``views`` asks)."""
    ious, ends, class_ids = [], [], []
    for obj, cloud, seg in sent_objects(segmenter, objects, protocol, seed, progress, views):
        ious.append(object_iou(seg.labels, cloud.labels).mean)
        ends.append(end_correct(seg.labels, cloud.labels, cloud.points))
        class_ids.append(obj.class_id)
    class_ids_np, ends_np = np.array(class_ids), np.array(ends)
    end_accuracy = {c.name: 100.0 * float(ends_np[class_ids_np == c.id].mean()) for c in CLASSES if (class_ids_np == c.id).any()}
    return ProtocolScores(summarize(np.array(ious), class_ids_np), end_accuracy)


def score_protocols(
    segmenter: Segmenter, objects: Sequence[LabelledObject], protocols: Iterable[str] = PROTOCOLS, progress: bool = True
) -> dict[str, ProtocolScores]:
    return {p: score_protocol(segmenter, objects, p, progress=progress) for p in protocols}


def protocol_tables(results: dict[str, ProtocolScores]) -> str:
    """Two Markdown tables: mIoU per class, and end accuracy per class, one row per protocol."""
    names = [c.name for c in CLASSES if any(c.name in r.scores.per_class for r in results.values())]
    lines = ["| protocol | gmIoU | " + " | ".join(names) + " |", "|---" * (len(names) + 2) + "|"]
    for protocol, r in results.items():
        lines.append(f"| {protocol} | {r.scores.gmiou:.2f} | " + " | ".join(f"{r.scores.per_class[n]:.2f}" for n in names) + " |")
    lines += ["", "| end accuracy (%) | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    for protocol, r in results.items():
        lines.append(f"| {protocol} | " + " | ".join(f"{r.end_accuracy[n]:.1f}" for n in names) + " |")
    return "\n".join(lines)


def as_metrics(results: dict[str, ProtocolScores]) -> dict:
    return {
        p: {
            "gmiou": round(r.scores.gmiou, 2),
            "class_miou": {k: round(v, 2) for k, v in r.scores.per_class.items()},
            "end_accuracy": {k: round(v, 1) for k, v in r.end_accuracy.items()},
        }
        for p, r in results.items()
    }


def frame_invariance(
    segmenter: Segmenter, objects: Sequence[LabelledObject], turns: int = 3, seed: int = PROTOCOL_SEED
) -> tuple[int, int, float]:
    """How many of the objects (the evaluation sends the first ten of each class), sent again in
    millimetres, translated by up to a metre and at a random yaw, get the same label on every
    point as sent in metres at rest: (identical clouds, clouds sent, worst share of points with
    the same label)."""
    rng = np.random.default_rng([seed, 99])
    same = total = 0
    worst = 1.0
    for obj in objects:
        base = segmenter.segment(obj.points, obj.class_id).labels
        for _ in range(turns):
            rotated = obj.points @ yaw_rotation(rng).T
            moved = (rotated + rng.uniform(-1.0, 1.0, 3)) * 1000.0
            share = float(np.mean(segmenter.segment(moved, obj.class_id).labels == base))
            same, total, worst = same + (share == 1.0), total + 1, min(worst, share)
    return same, total, worst
