"""Centre-and-scale into the unit sphere, the frame every network input is given in."""

from __future__ import annotations

import numpy as np


def normalize_points(points: np.ndarray, dtype: type = np.float32) -> tuple[np.ndarray, np.ndarray, float]:
    """Return (points in the unit sphere, centre, scale) with ``x_unit = (x - centre) / scale``.

    Training and serving both call this, so a cloud in the caller's metres or millimetres ends
    up in the same frame the network was trained on. The service keeps ``dtype`` float64 until the
    canonical yaw is applied: rounding to float32 first would make the yaw found depend on the
    frame the cloud came in, by float32 rounding, enough to move a label near 0.5 (a cloud in
    millimetres, translated and turned, then got other labels on up to 0.3 % of its points).
    """
    pts = np.asarray(points, dtype=np.float64)
    centre = pts.mean(axis=0)
    scale = float(np.linalg.norm(pts - centre, axis=1).max())
    if not np.isfinite(scale) or scale <= 0.0:
        scale = 1.0
    return ((pts - centre) / scale).astype(dtype), centre.astype(np.float32), scale


def canonical_yaw(points: np.ndarray) -> np.ndarray:
    """The rotation about z that puts the cloud's main horizontal axis on +x, heavier tail first.

    Clouds arrive with any yaw. DGCNN is not rotation invariant and learns yaw invariance only
    from many more steps than two CPU cores give, so every cloud is turned into this frame
    before the network, in training and in serving alike. The axis is the leading eigenvector
    of the x-y covariance; its sign is fixed by the third moment along it, so a knife's handle
    or a mug's handle falls on a consistent side.
    """
    xy = np.asarray(points, dtype=np.float64)[:, :2]
    xy = xy - xy.mean(axis=0)
    cov = xy.T @ xy / max(len(xy), 1)
    _, vecs = np.linalg.eigh(cov)
    axis = vecs[:, 1]
    if np.mean((xy @ axis) ** 3) < 0:
        axis = -axis
    c, s = axis
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def to_network_frame(points: np.ndarray) -> np.ndarray:
    """Canonical yaw applied to points already in the unit sphere (float32)."""
    return (np.asarray(points) @ canonical_yaw(points).T).astype(np.float32)
