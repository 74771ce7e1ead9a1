"""Centre-and-scale into the unit sphere, the frame every network input is given in."""

from __future__ import annotations

import numpy as np


def normalize_points(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Return (points in the unit sphere, centre, scale) with ``x_unit = (x - centre) / scale``.

    Training and serving both call this, so a cloud in the caller's metres or millimetres ends
    up in the same frame the network was trained on.
    """
    pts = np.asarray(points, dtype=np.float64)
    centre = pts.mean(axis=0)
    scale = float(np.linalg.norm(pts - centre, axis=1).max())
    if not np.isfinite(scale) or scale <= 0.0:
        scale = 1.0
    return ((pts - centre) / scale).astype(np.float32), centre.astype(np.float32), scale
