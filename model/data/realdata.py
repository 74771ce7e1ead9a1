"""Real grasp-labelled objects (voxel grids of mugs and knives) read in place, never copied.

The folder is research-only reference material beside the project (``../shared/realdata``);
it is optional everywhere: callers get ``None`` when it is absent and say so.
Each grid has axes of its own; ``up_axis`` picks which one becomes z, since the service
expects a z-up cloud.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from model.classes import resolve_class
from model.data.dataset import Split
from model.geometry.normalize import normalize_points
from model.geometry.resample import resample

DEFAULT_ROOT = Path(__file__).resolve().parents[3] / "shared" / "realdata"
FILES = {"mug": "mug_point_cloud_models_and_grasp_affordance.uint8.npz", "knife": "knife_point_cloud_models_and_grasp_affordance.uint8.npz"}
# Grid axis 2 is "up" for the mugs (the axis that scores far above the floor for every model
# tried, see scripts/realdata_check.py); the knives lie flat, so for them no axis is truly up.
UP_AXIS = 2


def voxels_to_points(grid: np.ndarray, grasp: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Occupied voxel centres jittered inside their voxel, labelled by the affordance grid."""
    idx = np.argwhere(grid > 0)
    points = idx + rng.uniform(-0.5, 0.5, idx.shape)
    return points.astype(np.float32), grasp[tuple(idx.T)].astype(np.uint8)


def up_axis(points: np.ndarray, axis: int) -> np.ndarray:
    """Reorder axes so that grid axis ``axis`` becomes z."""
    order = [a for a in range(3) if a != axis] + [axis]
    return points[:, order]


def iter_objects(root: Path = DEFAULT_ROOT):
    """Yield (class name, points, labels) per real object, or nothing when the folder is absent."""
    folder = Path(root) / "grasp-voxels"
    if not folder.exists():
        return
    for name, file in FILES.items():
        with np.load(folder / file) as z:
            grids = z[f"{name}_point_cloud_models"]
            grasps = z[f"{name}_point_cloud_grasp_affordance"]
        rng = np.random.default_rng(0)
        for grid, grasp in zip(grids, grasps):
            pts, lab = voxels_to_points(grid, grasp, rng)
            yield name, pts, lab


def realdata_split(root: Path = DEFAULT_ROOT, points: int = 2048, axis: int = UP_AXIS) -> Split | None:
    """The real objects as a split like the synthetic ones: ``points`` per object (a subset, or
    the object filled up by repeats: the same clouds for every network compared), z-up by
    ``axis``, in the unit sphere. ``None`` when the folder is absent."""
    clouds, labels, class_ids = [], [], []
    for name, pts, lab in iter_objects(root):
        sampled, source = resample(up_axis(pts, axis), points, "repeat")
        unit, _, _ = normalize_points(sampled)
        clouds.append(unit.astype(np.float32))
        labels.append(lab[source])
        class_ids.append(resolve_class(name).id)
    if not clouds:
        return None
    n = len(clouds)
    return Split(
        points=np.stack(clouds),
        labels=np.stack(labels),
        class_ids=np.array(class_ids, dtype=np.uint8),
        seeds=np.zeros(n, dtype=np.int64),
        scales=np.ones(n, dtype=np.float32),
        params=[{} for _ in range(n)],
    )
