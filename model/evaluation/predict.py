"""Run a network (eager or exported) over many shapes and score it with the one IoU."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from model.geometry.normalize import to_network_frame
from model.geometry.pose import CANDIDATES, UpPrior, candidate_frames
from model.metrics import SegmentationScores, object_ious, summarize
from model.network.dgcnn import class_part_scores

Network = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]


@torch.inference_mode()
def predict_graspable(
    network: Network,
    points: np.ndarray,
    class_ids: np.ndarray,
    neighbours: np.ndarray,
    batch_size: int = 8,
    up_prior: UpPrior | None = None,
    view: np.ndarray | None = None,
) -> np.ndarray:
    """(S, N, 3) points -> (S, N) graspable probability, softmax over the class's two parts.

    With ``up_prior`` the pose is taken as unknown and found as the service does for
    ``orientation=any``: six candidate poses per shape, the most believable kept. ``view`` is a
    3 x 3 map applied after the canonical frame (a mirror, a small yaw), for measuring
    test-time augmentation (``bench/tta.py``); rigid maps and mirrors keep the neighbourhoods.
    """
    if up_prior is None:
        framed = np.stack([to_network_frame(p) for p in points])
        if view is not None:
            framed = (framed @ np.asarray(view, dtype=np.float32).T).astype(np.float32)
        return _probabilities(network, framed, class_ids, neighbours, batch_size)
    if view is not None:
        raise ValueError("view is for upright clouds; with up_prior the pose search sets the frame")
    probs = candidate_probabilities(network, points, class_ids, neighbours, batch_size)
    return np.stack([p[up_prior.choose(p, int(c))] for p, c in zip(probs, class_ids, strict=True)])


def candidate_probabilities(
    network: Network, points: np.ndarray, class_ids: np.ndarray, neighbours: np.ndarray, batch_size: int = 8
) -> np.ndarray:
    """(S, 6, N): the graspable probability under each up candidate (model.geometry.pose)."""
    frames = np.concatenate([candidate_frames(p)[0] for p in points])
    probs = _probabilities(network, frames, np.repeat(class_ids, CANDIDATES), np.repeat(neighbours, CANDIDATES, axis=0), batch_size)
    return probs.reshape(len(points), CANDIDATES, -1)


@torch.inference_mode()
def _probabilities(network: Network, framed: np.ndarray, class_ids: np.ndarray, neighbours: np.ndarray, batch_size: int) -> np.ndarray:
    out = []
    for start in range(0, len(framed), batch_size):
        sl = slice(start, start + batch_size)
        pts = torch.from_numpy(framed[sl]).transpose(1, 2).contiguous()
        cls = torch.from_numpy(class_ids[sl].astype(np.int64))
        nbr = torch.from_numpy(neighbours[sl].astype(np.int64))
        scores = class_part_scores(network(pts, cls, nbr), cls)
        out.append(torch.softmax(scores, dim=1)[:, 1].numpy())
    return np.concatenate(out)


def score(probabilities: np.ndarray, labels: np.ndarray, class_ids: np.ndarray) -> SegmentationScores:
    """Arg-max over the two parts (probability > 0.5) scored against ground truth."""
    return summarize(object_ious(probabilities > 0.5, labels), class_ids)
