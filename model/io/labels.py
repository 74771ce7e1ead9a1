"""Ground-truth labels from users: graspable flags 0/1, or the 12-way part ids of the class."""

from __future__ import annotations

import numpy as np

from model.io.errors import PointCloudError


def graspable_flags(labels: np.ndarray, class_id: int) -> np.ndarray:
    """0/1 flags from either convention; anything else is an ``invalid_labels`` error.

    Part ids 2c and 2c + 1 are accepted because data exported from 12-label tools carries them;
    a 0/1 array is read as flags even for class 0, where both conventions agree.
    """
    lab = np.asarray(labels, dtype=np.int64).ravel()
    values = set(np.unique(lab).tolist())
    if values <= {0, 1}:
        return lab.astype(np.uint8)
    base = 2 * class_id
    if values <= {base, base + 1}:
        return (lab - base).astype(np.uint8)
    shown = sorted(values)[:8]
    raise PointCloudError(
        "invalid_labels",
        f"labels must be graspable flags 0/1 or this class's part ids {base}/{base + 1}; found values {shown}",
    )
