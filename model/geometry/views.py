"""Test-time views: the network's frame mirrored or turned a little, predictions averaged.

DGCNN's labels move a little under a mirror or a small yaw of its input although the object
does not, and averaging a few views cancels part of that noise (``bench/tta.py`` measures it).
A mirror or a rotation keeps every distance, so one mesh neighbourhood serves every view and a
view costs one more forward pass and nothing else. Views are applied after the canonical frame
(``model.geometry.normalize``), or after the pose found for ``orientation=any``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation


def _yaw(deg: float) -> np.ndarray:
    return Rotation.from_euler("z", deg, degrees=True).as_matrix()


VIEWS: dict[str, np.ndarray] = {
    "identity": np.eye(3),
    "mirror y": np.diag([1.0, -1.0, 1.0]),
    "yaw +15": _yaw(15.0),
    "yaw -15": _yaw(-15.0),
    "mirror x": np.diag([-1.0, 1.0, 1.0]),
    "yaw 180": _yaw(180.0),
}
# The views a request for n of them gets, the first n of these, in the order that gave the most
# per forward pass on validation (bench/tta.py). The first is the identity, the view alone.
SERVED = ("identity", "mirror y", "yaw +15", "yaw -15", "mirror x", "yaw 180")
MAX_VIEWS = len(SERVED)


def served_views(count: int) -> tuple[np.ndarray, ...]:
    """The 3 x 3 maps of the first ``count`` served views."""
    if not 1 <= count <= MAX_VIEWS:
        raise ValueError(f"views must be 1 to {MAX_VIEWS}, got {count}")
    return tuple(VIEWS[name] for name in SERVED[:count])


def apply_views(framed: np.ndarray, views: Sequence[np.ndarray]) -> np.ndarray:
    """(..., N, 3) points in the network frame -> (V, ..., N, 3), one copy per view (float32)."""
    pts = np.asarray(framed, dtype=np.float64)
    return np.stack([pts @ np.asarray(v, dtype=np.float64).T for v in views]).astype(np.float32)
