"""Deterministic resampling to the network's point count and carrying labels back.

Uploads have any size; the network wants 2,048 points. A uniform random subset (fixed seed)
keeps the upload's density, as the area-uniform training samples have, and makes the same
upload give the same answer. A received point that was sampled keeps its own label (a smaller
upload is sampled whole, then repeated); any other takes its nearest sampled point's label.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

RESAMPLE_SEED = 20_480


def resample_indices(count: int, target: int, seed: int = RESAMPLE_SEED) -> np.ndarray:
    """Indices into the upload: a subset when it has more points, all plus repeats when fewer."""
    rng = np.random.default_rng(seed)
    if count >= target:
        return np.sort(rng.choice(count, size=target, replace=False))
    extra = rng.choice(count, size=target - count, replace=True)
    return np.concatenate([np.arange(count), np.sort(extra)])


def nearest_sampled(points: np.ndarray, sampled: np.ndarray) -> np.ndarray:
    """For every received point, the index of the nearest sampled point."""
    _, idx = cKDTree(sampled).query(points, k=1)
    return np.asarray(idx, dtype=np.int64)
