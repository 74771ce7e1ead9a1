"""The one IoU definition, used by training, evaluation, reports and the service.

Per object: IoU of the graspable part and of the non-graspable part, and their mean; a part
absent from both prediction and truth scores 1.0 (nothing to find, nothing wrongly found).
Class mIoU is the mean over that class's objects; gmIoU the mean over classes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model.classes import CLASSES


@dataclass(frozen=True)
class ObjectIoU:
    graspable: float
    non_graspable: float

    @property
    def mean(self) -> float:
        return 0.5 * (self.graspable + self.non_graspable)


def _part_iou(pred: np.ndarray, truth: np.ndarray) -> float:
    union = np.logical_or(pred, truth).sum()
    if union == 0:
        return 1.0
    return float(np.logical_and(pred, truth).sum() / union)


def object_iou(pred: np.ndarray, truth: np.ndarray) -> ObjectIoU:
    """IoU of one object's 0/1 graspable predictions against its 0/1 ground truth."""
    p = np.asarray(pred).astype(bool).ravel()
    t = np.asarray(truth).astype(bool).ravel()
    if p.shape != t.shape:
        raise ValueError(f"prediction has {p.size} labels but ground truth has {t.size}")
    return ObjectIoU(graspable=_part_iou(p, t), non_graspable=_part_iou(~p, ~t))


def object_ious(preds: np.ndarray, truths: np.ndarray) -> np.ndarray:
    """Mean IoU per object for (S, N) label arrays, as a (S,) array."""
    return np.array([object_iou(p, t).mean for p, t in zip(preds, truths)], dtype=np.float64)


@dataclass
class SegmentationScores:
    """Per-class mIoU and gmIoU, in percent, plus the per-object IoUs behind them."""

    per_class: dict[str, float]
    gmiou: float
    per_object: np.ndarray
    class_ids: np.ndarray


def summarize(per_object: np.ndarray, class_ids: np.ndarray) -> SegmentationScores:
    """Class mIoU = mean over objects of the class; gmIoU = mean over classes present."""
    per_class = {}
    for cls in CLASSES:
        mask = class_ids == cls.id
        if mask.any():
            per_class[cls.name] = 100.0 * float(per_object[mask].mean())
    gmiou = float(np.mean(list(per_class.values()))) if per_class else float("nan")
    return SegmentationScores(per_class=per_class, gmiou=gmiou, per_object=per_object, class_ids=class_ids)
