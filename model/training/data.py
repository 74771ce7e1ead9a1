"""Batches for training and evaluation, with transform-block neighbourhoods computed once.

Mesh neighbourhoods cost tens of milliseconds per shape on the CPU, more than a training step
can spare, and rigid augmentation does not change them, so they are computed once per
(shape, point subset) and cached under ``data/cache/``.
"""

from __future__ import annotations

from dataclasses import dataclass
from multiprocessing import Pool
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from model.classes import resolve_class
from model.data.augment import augment
from model.data.dataset import Split, perturb_shape
from model.geometry.neighbourhood import neighbourhood
from model.geometry.normalize import to_network_frame


def _one(args: tuple[np.ndarray, int, str]) -> np.ndarray:
    points, k, method = args
    return neighbourhood(points, k, method).indices.astype(np.int16)


def compute_neighbourhoods(points: np.ndarray, k: int, method: str, workers: int = 2, desc: str = "neighbours") -> np.ndarray:
    """(S, N, 3) -> (S, N, k) int16 neighbour indices, in parallel over shapes."""
    jobs = [(p, k, method) for p in points]
    if workers <= 1:
        return np.stack([_one(j) for j in tqdm(jobs, desc=desc, unit="shape")])
    with Pool(workers) as pool:
        return np.stack(list(tqdm(pool.imap(_one, jobs, chunksize=8), total=len(jobs), desc=desc, unit="shape")))


@dataclass
class CachedSubsets:
    """Point subsets of every shape and their neighbourhoods: (S, V, P) and (S, V, P, k)."""

    subsets: np.ndarray
    neighbours: np.ndarray


def cached_subsets(
    split: Split, name: str, points: int, variants: int, k: int, method: str, cache_dir: Path, seed: int = 0
) -> CachedSubsets:
    """``variants`` random subsets of ``points`` points per shape (all points if equal)."""
    n_all = split.points.shape[1]
    if points >= n_all:
        variants = 1
    path = cache_dir / f"{name}_{split.fingerprint()}_{method}_p{points}_v{variants}_k{k}_s{seed}.npz"
    if path.exists():
        with np.load(path) as z:
            return CachedSubsets(z["subsets"], z["neighbours"])
    rng = np.random.default_rng(seed)
    if points >= n_all:
        subsets = np.broadcast_to(np.arange(n_all), (len(split), 1, n_all)).copy()
    else:
        subsets = np.stack(
            [np.stack([np.sort(rng.choice(n_all, points, replace=False)) for _ in range(variants)]) for _ in range(len(split))]
        )
    flat = subsets.reshape(-1, subsets.shape[-1])
    shape_index = np.repeat(np.arange(len(split)), subsets.shape[1])
    clouds = split.points[shape_index[:, None], flat]
    neighbours = compute_neighbourhoods(clouds, k, method, desc=f"{name} {method} {points}")
    neighbours = neighbours.reshape(len(split), subsets.shape[1], points, k)
    cache_dir.mkdir(parents=True, exist_ok=True)
    np.savez(path, subsets=subsets.astype(np.int16), neighbours=neighbours)
    return CachedSubsets(subsets.astype(np.int16), neighbours)


@dataclass
class CachedClouds:
    """Resampled clouds of every shape, with labels and neighbourhoods: (S, V, P, 3), (S, V, P),
    (S, V, P, k). Unlike subsets they are not drawn from the stored points, so they are kept whole."""

    points: np.ndarray
    labels: np.ndarray
    neighbours: np.ndarray


def cached_resampled(split: Split, name: str, kinds: list[str], k: int, method: str, cache_dir: Path, seed: int = 0) -> CachedClouds:
    """One cloud per shape and kind (``"resample"``, ``"uneven_density"``, ``"partial_view"``),
    so training sees the density and occlusion a real scan has, fixed per run for the cache."""
    path = cache_dir / f"{name}_{split.fingerprint()}_{method}_{'+'.join(kinds)}_k{k}_s{seed}.npz"
    if path.exists():
        with np.load(path) as z:
            return CachedClouds(z["points"], z["labels"], z["neighbours"])
    rng = np.random.default_rng(seed)
    clouds, labels = [], []
    for i in tqdm(range(len(split)), desc=f"{name} {'+'.join(kinds)}", unit="shape"):
        for kind in kinds:
            pts, lab = perturb_shape(kind, split.points[i], split.labels[i], int(split.class_ids[i]), int(split.seeds[i]), rng)
            clouds.append(pts.astype(np.float32))
            labels.append(lab.astype(np.uint8))
    neighbours = compute_neighbourhoods(np.stack(clouds), k, method, desc=f"{name} {method} resampled")
    shape = (len(split), len(kinds))
    out = CachedClouds(
        np.stack(clouds).reshape(*shape, *clouds[0].shape),
        np.stack(labels).reshape(*shape, -1),
        neighbours.reshape(*shape, *neighbours.shape[1:]),
    )
    cache_dir.mkdir(parents=True, exist_ok=True)
    np.savez(path, points=out.points, labels=out.labels, neighbours=out.neighbours)
    return out


def take_subsets(split: Split, cache: CachedSubsets) -> tuple[np.ndarray, np.ndarray]:
    """Points (S, P, 3) and labels (S, P) of each shape's first cached subset."""
    subset = cache.subsets[:, 0].astype(np.int64)
    points = np.take_along_axis(split.points, subset[:, :, None], axis=1)
    return points, np.take_along_axis(split.labels, subset, axis=1)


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
            pts.append(to_network_frame(p))
            nbr.append(n.astype(np.int64))
            lab.append(y)
        yield (
            torch.from_numpy(np.stack(pts)).float().transpose(1, 2).contiguous(),
            torch.from_numpy(split.class_ids[chosen].astype(np.int64)),
            torch.from_numpy(np.stack(nbr)),
            torch.from_numpy(np.stack(lab).astype(np.int64)),
        )
