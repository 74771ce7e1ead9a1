"""The network alone over many prepared clouds, batched: training's validation and analyses.

This is not the served recipe (no pose search, views or smoothing: those live only in
``model.inference.Segmenter``, which ``graspseg-evaluate`` runs). Training scores its epochs here
because the clouds and their neighbourhoods are prepared once and cached, and the benchmarks that
study the raw network (``bench/``) start from the same probabilities.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch

from model.data.cache import cached_subsets, take_subsets
from model.data.dataset import Split
from model.geometry.normalize import to_network_frame
from model.geometry.pose import CANDIDATES, candidate_frames
from model.inference import Network, graspable_probability
from model.metrics import SegmentationScores, object_ious, summarize


@torch.inference_mode()
def predict_graspable(
    network: Network, points: np.ndarray, class_ids: np.ndarray, neighbours: np.ndarray, batch_size: int = 8
) -> np.ndarray:
    """(S, N, 3) z-up clouds in the unit sphere -> (S, N) graspable probability of the network
    alone, each cloud turned to the canonical yaw first as the service does."""
    framed = np.stack([to_network_frame(p) for p in points])
    return network_probabilities(network, framed, class_ids, neighbours, batch_size)


def candidate_probabilities(
    network: Network, points: np.ndarray, class_ids: np.ndarray, neighbours: np.ndarray, batch_size: int = 8
) -> tuple[np.ndarray, np.ndarray]:
    """(S, N, 3) clouds in the unit sphere -> their (S, 6, N, 3) up-candidate frames
    (``model.geometry.pose.candidate_frames``) and (S, 6, N) the network's graspable probability
    under each: what the pose rule (``UpPrior.choose``) chooses from, for ``bench/pose.py``."""
    frames = np.stack([candidate_frames(p)[0] for p in points])
    flat = frames.reshape(-1, *frames.shape[2:])
    probs = network_probabilities(network, flat, np.repeat(class_ids, CANDIDATES), np.repeat(neighbours, CANDIDATES, axis=0), batch_size)
    return frames, probs.reshape(len(frames), CANDIDATES, -1)


@torch.inference_mode()
def network_probabilities(
    network: Network, framed: np.ndarray, class_ids: np.ndarray, neighbours: np.ndarray, batch_size: int = 8
) -> np.ndarray:
    """(S, N, 3) clouds already in the network frame -> (S, N), ``batch_size`` clouds a pass."""
    return graspable_probability(network, framed, class_ids, neighbours, batch_size)


def score(probabilities: np.ndarray, labels: np.ndarray, class_ids: np.ndarray) -> SegmentationScores:
    """Arg-max over the two parts (probability > 0.5) scored against ground truth."""
    return summarize(object_ious(probabilities > 0.5, labels), class_ids)


class SplitProbabilities(NamedTuple):
    """What scoring a split with the network alone saw: the points scored (S, P, 3), their labels
    (S, P), the neighbours the network was given (S, P, k) and the graspable probabilities (S, P)."""

    points: np.ndarray
    labels: np.ndarray
    neighbours: np.ndarray
    probs: np.ndarray


def split_probabilities(
    network: Network,
    k: int,
    method: str,
    split: Split,
    name: str,
    cache_dir: Path,
    points: int | None = None,
    view: np.ndarray | None = None,
    graph: str = "delaunay",
) -> SplitProbabilities:
    """The network alone on one split (``points`` of each shape, all by default), neighbourhoods
    cached under ``cache_dir`` by ``name``; ``view`` (3 x 3) is applied in the network frame, one
    test-time view of ``model.geometry.views``, for the analyses in ``bench/``."""
    cache = cached_subsets(split, name, points or split.points.shape[1], 1, k, method, cache_dir, graph=graph)
    pts, labels = take_subsets(split, cache)
    nbr = np.asarray(cache.neighbours[:, 0])
    framed = np.stack([to_network_frame(p) for p in pts])
    if view is not None:
        framed = (framed @ np.asarray(view).T).astype(np.float32)
    return SplitProbabilities(pts, labels, nbr, network_probabilities(network, framed, split.class_ids, nbr))
