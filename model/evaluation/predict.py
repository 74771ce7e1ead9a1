"""Run a network (eager or exported) over many shapes and score it with the one IoU."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import torch

from model.geometry.normalize import to_network_frame
from model.geometry.pose import CANDIDATES, UpPrior, candidate_frames
from model.geometry.smoothing import MeshSmoothing
from model.geometry.views import apply_views, served_views
from model.inference import graspable_probability
from model.metrics import SegmentationScores, object_ious, summarize

Network = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]
IDENTITY = served_views(1)


@torch.inference_mode()
def predict_graspable(
    network: Network,
    points: np.ndarray,
    class_ids: np.ndarray,
    neighbours: np.ndarray,
    batch_size: int = 8,
    up_prior: UpPrior | None = None,
    views: Sequence[np.ndarray] = IDENTITY,
    smoothing: MeshSmoothing | None = None,
) -> np.ndarray:
    """(S, N, 3) points -> (S, N) graspable probability, softmax over the class's two parts.

    With ``up_prior`` the pose is taken as unknown and found as the service does for
    ``orientation=any``: six candidate poses per shape, the most believable kept. ``views`` are
    3 x 3 maps applied after the canonical frame or the pose found, their probabilities averaged,
    as the service does for a request's ``views`` (``model.geometry.views``). ``smoothing``, last,
    as the service does when the weights card names a rule (``model.geometry.smoothing``); the pose
    is chosen on the network's own probabilities.
    """
    probs = _unsmoothed(network, points, class_ids, neighbours, batch_size, up_prior, tuple(views))
    return probs if smoothing is None else smoothing.apply(probs, neighbours)


def _unsmoothed(
    network: Network,
    points: np.ndarray,
    class_ids: np.ndarray,
    neighbours: np.ndarray,
    batch_size: int,
    up_prior: UpPrior | None,
    views: tuple[np.ndarray, ...],
) -> np.ndarray:
    if up_prior is None:
        framed = np.stack([to_network_frame(p) for p in points])
        return np.mean([_probabilities(network, f, class_ids, neighbours, batch_size) for f in apply_views(framed, views)], axis=0)
    if not np.allclose(views[0], np.eye(3)):
        raise ValueError("with up_prior the first view must be the identity, the one the pose search scores")
    frames, probs = candidate_probabilities(network, points, class_ids, neighbours, batch_size)
    chosen = np.array([up_prior.choose(p, int(c)) for p, c in zip(probs, class_ids, strict=True)])
    shapes = np.arange(len(points))
    per_view = [probs[shapes, chosen]]
    if len(views) > 1:
        framed = frames[shapes, chosen]
        per_view += [_probabilities(network, f, class_ids, neighbours, batch_size) for f in apply_views(framed, views[1:])]
    return np.mean(per_view, axis=0)


def candidate_probabilities(
    network: Network, points: np.ndarray, class_ids: np.ndarray, neighbours: np.ndarray, batch_size: int = 8
) -> tuple[np.ndarray, np.ndarray]:
    """(S, N, 3) clouds in the unit sphere -> their (S, 6, N, 3) up-candidate frames
    (``model.geometry.pose.candidate_frames``) and (S, 6, N) the graspable probability under each.
    The frames are built here, not by callers, so every caller turns the clouds the same way;
    they are returned for the views a caller runs on the candidate it keeps."""
    frames = np.stack([candidate_frames(p)[0] for p in points])
    flat = frames.reshape(-1, *frames.shape[2:])
    probs = _probabilities(network, flat, np.repeat(class_ids, CANDIDATES), np.repeat(neighbours, CANDIDATES, axis=0), batch_size)
    return frames, probs.reshape(len(frames), CANDIDATES, -1)


@torch.inference_mode()
def _probabilities(network: Network, framed: np.ndarray, class_ids: np.ndarray, neighbours: np.ndarray, batch_size: int) -> np.ndarray:
    out = []
    for start in range(0, len(framed), batch_size):
        sl = slice(start, start + batch_size)
        out.append(graspable_probability(network, framed[sl], class_ids[sl], neighbours[sl]))
    return np.concatenate(out)


def score(probabilities: np.ndarray, labels: np.ndarray, class_ids: np.ndarray) -> SegmentationScores:
    """Arg-max over the two parts (probability > 0.5) scored against ground truth."""
    return summarize(object_ious(probabilities > 0.5, labels), class_ids)
