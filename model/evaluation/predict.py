"""Run a network (eager or exported) over many shapes and score it with the one IoU."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from model.geometry.normalize import to_network_frame
from model.metrics import SegmentationScores, object_ious, summarize
from model.network.dgcnn import class_part_scores

Network = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]


@torch.inference_mode()
def predict_graspable(
    network: Network, points: np.ndarray, class_ids: np.ndarray, neighbours: np.ndarray, batch_size: int = 8
) -> np.ndarray:
    """(S, N, 3) points -> (S, N) graspable probability, softmax over the class's two parts."""
    out = []
    for start in range(0, len(points), batch_size):
        sl = slice(start, start + batch_size)
        framed = np.stack([to_network_frame(p) for p in points[sl]])
        pts = torch.from_numpy(framed).transpose(1, 2).contiguous()
        cls = torch.from_numpy(class_ids[sl].astype(np.int64))
        nbr = torch.from_numpy(neighbours[sl].astype(np.int64))
        scores = class_part_scores(network(pts, cls, nbr), cls)
        out.append(torch.softmax(scores, dim=1)[:, 1].numpy())
    return np.concatenate(out)


def score(probabilities: np.ndarray, labels: np.ndarray, class_ids: np.ndarray) -> SegmentationScores:
    """Arg-max over the two parts (probability > 0.5) scored against ground truth."""
    return summarize(object_ious(probabilities > 0.5, labels), class_ids)
