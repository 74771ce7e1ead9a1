"""Batches for training, drawn from the cached clouds and neighbourhoods (``model.data.cache``)."""

from __future__ import annotations

import numpy as np
import torch

from model.classes import resolve_class
from model.data.augment import augment, frame_flip, frame_yaw
from model.data.cache import CachedClouds, CachedSubsets
from model.data.dataset import Split
from model.geometry.normalize import to_network_frame


def epoch_order(split: Split, rng: np.random.Generator, class_repeat: dict[str, int] | None = None, shuffle: bool = True) -> np.ndarray:
    """The shape indices one epoch visits.

    Eyeglasses hold most of what the network still gets wrong (those with folded temples score
    about 60 on the training split while the rest score 94), and one visit per epoch gives them
    too little of the gradient. ``class_repeat`` (class name -> visits per epoch) lets a class be
    seen more often without copying its shapes: each visit draws its own cloud and augmentation.
    """
    repeats = np.ones(len(split), dtype=np.int64)
    for name, times in (class_repeat or {}).items():
        if times < 1:
            raise ValueError(f"class_repeat for {name!r} must be at least 1, got {times}")
        repeats[split.class_ids == resolve_class(name).id] = int(times)
    order = np.repeat(np.arange(len(split)), repeats)
    return rng.permutation(order) if shuffle else order


def batches(
    split: Split,
    cache: CachedSubsets,
    batch_size: int,
    rng: np.random.Generator,
    augmentation: dict | None,
    shuffle: bool = True,
    resampled: CachedClouds | None = None,
    order: np.ndarray | None = None,
):
    """Yield (points (B,3,P), class ids (B,), neighbours (B,P,k), labels (B,P)) tensors.

    Each shape contributes one of its cached subsets or resampled clouds, drawn uniformly.
    ``order`` (from ``epoch_order``) is the shapes to visit; by default each once.
    """
    if order is None:
        order = epoch_order(split, rng, shuffle=shuffle)
    n_subsets = cache.subsets.shape[1]
    n_choices = n_subsets + (resampled.points.shape[1] if resampled is not None and shuffle else 0)
    for start in range(0, len(order), batch_size):
        chosen = order[start : start + batch_size]
        pts, nbr, lab = [], [], []
        for s in chosen:
            v = int(rng.integers(n_choices)) if shuffle else 0
            if v < n_subsets:
                subset = cache.subsets[s, v].astype(np.int64)
                p, n, y = split.points[s, subset], cache.neighbours[s, v], split.labels[s, subset]
            else:
                r = v - n_subsets
                p, n, y = resampled.points[s, r], resampled.neighbours[s, r], resampled.labels[s, r]
            if augmentation:
                p = augment(p, rng, augmentation)
            framed = to_network_frame(p)
            if augmentation and augmentation.get("frame_yaw_deg", 0.0) > 0:
                framed = frame_yaw(framed, rng, augmentation["frame_yaw_deg"])
            if augmentation and augmentation.get("frame_flip", 0.0) > 0:
                framed = frame_flip(framed, rng, augmentation["frame_flip"])
            pts.append(framed)
            nbr.append(n.astype(np.int64))
            lab.append(y)
        yield (
            torch.from_numpy(np.stack(pts)).float().transpose(1, 2).contiguous(),
            torch.from_numpy(split.class_ids[chosen].astype(np.int64)),
            torch.from_numpy(np.stack(nbr)),
            torch.from_numpy(np.stack(lab).astype(np.int64)),
        )
