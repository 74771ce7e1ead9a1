"""Knife handles against blades, in a 32-cell voxel map: real knives beside generated ones.

    python bench/knife_profiles.py [--shapes 150]

For each knife, along its principal (long) axis: the median width and thickness in voxels of the
graspable part and of the blade's far half, for the real knives of ``../shared/realdata`` (read
in place, when present) and for generated knives voxelised the same way. Prints percentiles of
the handle-to-blade thickness and width ratios: what the generator's flat and wide handles
(``model/data/objects/knife.py``) were drawn to match.
"""

from __future__ import annotations

import argparse

import numpy as np

from model.classes import resolve_class
from model.data.generate import sample_shape
from model.data.realdata import DEFAULT_ROOT, FILES

PERCENTILES = (10, 25, 50, 75, 90)


def profile(cells: np.ndarray, graspable: np.ndarray) -> tuple[float, float, float, float]:
    """(handle width, handle thickness, blade width, blade thickness) in cells, medians over slices."""
    centred = cells - cells.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    p = centred @ vt.T
    if p[graspable, 0].mean() > 0:
        p[:, 0] *= -1
    slices = np.round(p[:, 0]).astype(int)

    def widths(mask: np.ndarray) -> tuple[float, float]:
        w, t = [], []
        for s in np.unique(slices[mask]):
            m = mask & (slices == s)
            w.append(np.ptp(p[m, 1]) + 1)
            t.append(np.ptp(p[m, 2]) + 1)
        return float(np.median(w)), float(np.median(t))

    return (*widths(graspable), *widths(p[:, 0] > 0.2 * p[:, 0].max()))


def real_profiles() -> np.ndarray | None:
    path = DEFAULT_ROOT / "grasp-voxels" / FILES["knife"]
    if not path.exists():
        return None
    with np.load(path) as z:
        grids, grasps = z["knife_point_cloud_models"], z["knife_point_cloud_grasp_affordance"]
    rows = []
    for grid, grasp in zip(grids, grasps):
        cells = np.argwhere(grid > 0).astype(float)
        rows.append(profile(cells, grasp[tuple(cells.astype(int).T)] > 0))
    return np.array(rows)


def generated_profiles(count: int) -> np.ndarray:
    knife = resolve_class("knife").id
    rows = []
    for seed in range(count):
        shape = sample_shape(knife, seed)
        centred = shape.points - shape.points.mean(axis=0)
        _, _, vt = np.linalg.svd(centred, full_matrices=False)
        length = np.ptp(centred @ vt[0])
        cells = np.floor(shape.points / length * 31).astype(int)
        keys, inverse = np.unique(cells, axis=0, return_inverse=True)
        share = np.bincount(inverse.ravel(), weights=(shape.labels > 0).astype(float)) / np.bincount(inverse.ravel())
        rows.append(profile(keys.astype(float), share > 0.5))
    return np.array(rows)


def report(name: str, rows: np.ndarray) -> None:
    print(f"{name} ({len(rows)} knives), percentiles {PERCENTILES}")
    print("  handle / blade thickness", np.percentile(rows[:, 1] / rows[:, 3], PERCENTILES).round(2))
    print("  handle / blade width    ", np.percentile(rows[:, 0] / rows[:, 2], PERCENTILES).round(2))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shapes", type=int, default=150)
    args = parser.parse_args()
    real = real_profiles()
    if real is None:
        print(f"no real knives at {DEFAULT_ROOT}")
    else:
        report("real (shared/realdata)", real)
    report("generated", generated_profiles(args.shapes))


if __name__ == "__main__":
    main()
