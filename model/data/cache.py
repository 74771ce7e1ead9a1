"""Point subsets and resampled clouds of a split with their neighbourhoods, computed once.

Mesh neighbourhoods cost milliseconds per shape on the CPU, more than a training step
can spare, and rigid augmentation does not change them, so they are computed once per
(shape, point subset) and cached under ``data/cache/``, keyed by the split's fingerprint and by the
code that makes a cached cloud (``code_fingerprint``), so a changed protocol or graph cannot be
read back from a file the old code wrote. Training and the analyses in ``bench/`` read them from here.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import cache
from multiprocessing import Pool
from pathlib import Path

import numpy as np
from tqdm import tqdm

from model.data.dataset import Split, perturb_shape
from model.geometry.neighbourhood import neighbourhood


def _one(args: tuple[np.ndarray, int, str, str]) -> np.ndarray:
    points, k, method, graph = args
    return neighbourhood(points, k, method, graph=graph).indices.astype(np.int16)


# the modules whose code decides a cached cloud's points, labels or neighbours
CACHED_CODE = (
    "data/dataset.py",
    "data/augment.py",
    "data/protocols.py",
    "geometry/neighbourhood.py",
    "geometry/resample.py",
    "geometry/surface_graph.py",
)


@cache
def code_fingerprint() -> str:
    """Eight hex digits of the sha256 of ``CACHED_CODE``: any edit there names new cache files."""
    root = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256()
    for name in CACHED_CODE:
        digest.update((root / name).read_bytes())
    return digest.hexdigest()[:8]


def _tag(method: str, graph: str) -> str:
    """The neighbourhood's and the code's part of a cache file name."""
    graph_tag = method if method != "mesh" or graph == "delaunay" else f"{method}-{graph}"
    return f"{graph_tag}_c{code_fingerprint()}"


def compute_neighbourhoods(
    points: np.ndarray, k: int, method: str, workers: int = 2, desc: str = "neighbours", graph: str = "delaunay"
) -> np.ndarray:
    """(S, N, 3) -> (S, N, k) int16 neighbour indices, in parallel over shapes."""
    jobs = [(p, k, method, graph) for p in points]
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
    split: Split, name: str, points: int, variants: int, k: int, method: str, cache_dir: Path, seed: int = 0, graph: str = "delaunay"
) -> CachedSubsets:
    """``variants`` random subsets of ``points`` points per shape (all points if equal)."""
    n_all = split.points.shape[1]
    if points >= n_all:
        variants = 1
    path = cache_dir / f"{name}_{split.fingerprint()}_{_tag(method, graph)}_p{points}_v{variants}_k{k}_s{seed}.npz"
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
    neighbours = compute_neighbourhoods(clouds, k, method, desc=f"{name} {method} {points}", graph=graph)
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


def cached_resampled(
    split: Split, name: str, kinds: list[str], k: int, method: str, cache_dir: Path, seed: int = 0, graph: str = "delaunay"
) -> CachedClouds:
    """One cloud per shape and kind (``"resample"``, ``"uneven_density"``, ``"partial_view"``),
    so training sees the density and occlusion a real scan has, fixed per run for the cache."""
    path = cache_dir / f"{name}_{split.fingerprint()}_{_tag(method, graph)}_{'+'.join(kinds)}_k{k}_s{seed}.npz"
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
    neighbours = compute_neighbourhoods(np.stack(clouds), k, method, desc=f"{name} {method} resampled", graph=graph)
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
