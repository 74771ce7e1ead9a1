"""The paper's weighted cross-entropy over each class's two parts.

Small graspable parts (a bottle cap is ~7% of its points) would otherwise be drowned out by
the body; per class, D_i = (n_1 + n_2) / n_i and w_i = D_i / (D_1 + D_2) from training counts.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from model.classes import NUM_CLASSES


def class_loss_weights(labels: np.ndarray, class_ids: np.ndarray) -> np.ndarray:
    """(6, 2) weights [non-graspable, graspable] per class from (S, N) labels and (S,) ids."""
    weights = np.full((NUM_CLASSES, 2), 0.5)
    for c in range(NUM_CLASSES):
        lab = labels[class_ids == c]
        if lab.size == 0:
            continue
        counts = np.array([(lab == 0).sum(), (lab == 1).sum()], dtype=np.float64)
        if (counts == 0).any():
            continue
        d = counts.sum() / counts
        weights[c] = d / d.sum()
    return weights


def weighted_part_loss(part_scores: Tensor, labels: Tensor, class_ids: Tensor, weights: Tensor | None) -> Tensor:
    """Cross-entropy on (B, 2, N) class-part scores; per-point weight from its class and label.

    ``weights=None`` is the unweighted ablation. Normalised by the weight sum, as PyTorch's
    weighted ``cross_entropy`` does, so the two losses sit on the same scale.
    """
    per_point = torch.nn.functional.cross_entropy(part_scores, labels.long(), reduction="none")
    if weights is None:
        return per_point.mean()
    w = weights[class_ids.long().unsqueeze(1), labels.long()]
    return (per_point * w).sum() / w.sum()
