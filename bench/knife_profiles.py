"""Knife handles against blades, in a 32-cell voxel map: real knives beside generated ones.

    python bench/knife_profiles.py [--shapes 150] [--served weights/graspseg_dgcnn.pt]

For each knife, along its principal (long) axis: the median width and thickness in voxels of the
graspable part and of the blade's far half, for the real knives of ``../shared/realdata`` (read
in place, when present) and for generated knives voxelised the same way. Prints percentiles of
the handle-to-blade thickness and width ratios: what the generator's flat and wide handles
(``model/data/objects/knife.py``) were drawn to match.

With ``--served``, the real knives are also sent as the ``tabletop`` protocol sends them and the
served labels are set against the real labels, which mark a patch of the handle where a gripper
closes rather than the whole handle: on the knives whose handle end is right, how much of the
patch the served part covers (recall), how much of the served part is patch (precision), and how
far each reaches along the knife. That separates the two costs in the real knives' IoU: the
wrong end, which the model can fix, and the label convention, which a handle segmenter cannot.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from model.classes import resolve_class
from model.data.generate import sample_shape
from model.data.realdata import DEFAULT_ROOT, FILES

PERCENTILES = (10, 25, 50, 75, 90)


def axial(points: np.ndarray, graspable: np.ndarray) -> np.ndarray:
    """Each point's place along the principal axis, 0 at the graspable end and 1 at the other."""
    centred = points - points.mean(axis=0)
    along = centred @ np.linalg.svd(centred, full_matrices=False)[2][0]
    if along[graspable].mean() > 0:
        along = -along
    return (along - along.min()) / np.ptp(along)


def profile(cells: np.ndarray, graspable: np.ndarray) -> tuple[float, float, float, float, float]:
    """(handle width, handle thickness, blade width, blade thickness) in cells, medians over
    slices, and how far the graspable part reaches along the knife (0 at its end, 1 at the tip)."""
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

    along = (p[:, 0] - p[:, 0].min()) / np.ptp(p[:, 0])  # axial(cells, graspable), from the axes already found
    return (*widths(graspable), *widths(p[:, 0] > 0.2 * p[:, 0].max()), float(np.quantile(along[graspable], 0.98)))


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
    print("  graspable part's reach  ", np.percentile(rows[:, 4], PERCENTILES).round(2))


def served_against_patches(weights: Path) -> None:
    """The served labels on the real knives (``tabletop``) against their patch labels."""
    from model.data.protocols import PROTOCOLS, client_cloud, end_correct
    from model.evaluation.protocols import PROTOCOL_SEED, real_objects
    from model.inference import Segmenter
    from model.metrics import object_iou

    segmenter = Segmenter.from_file(weights)
    knife = resolve_class("knife").id
    knives = [o for o in real_objects(DEFAULT_ROOT) if o.class_id == knife]
    rows = []
    for i, obj in enumerate(knives):
        cloud = client_cloud("tabletop", obj.points, obj.labels, np.random.default_rng([PROTOCOL_SEED, PROTOCOLS.index("tabletop"), i]))
        served = segmenter.segment(cloud.points, knife, cloud.orientation).labels.astype(bool)
        truth = cloud.labels.astype(bool)
        if not truth.any():
            continue
        along = axial(cloud.points, truth)
        both = float((served & truth).sum())
        rows.append(
            (
                object_iou(served, truth).mean,
                end_correct(served, truth, cloud.points),
                both / truth.sum(),
                both / max(served.sum(), 1),
                truth.mean(),
                served.mean(),
                np.quantile(along[truth], 0.98),
                np.quantile(along[served], 0.98) if served.any() else np.nan,
            )
        )
    r = np.array(rows, dtype=float)
    right = r[:, 1] > 0
    print(f"served on real knives, tabletop ({len(r)} knives): mIoU {100 * r[:, 0].mean():.2f}, right end {100 * right.mean():.1f} %")
    print(f"  right end ({right.sum():.0f}): mIoU {100 * r[right, 0].mean():.2f}")
    print(f"  wrong end ({(~right).sum():.0f}): mIoU {100 * r[~right, 0].mean():.2f}")
    print(f"  right end: patch covered by the served part (recall) {r[right, 2].mean():.3f}")
    print(f"  right end: served part on the patch (precision) {r[right, 3].mean():.3f}")
    print(f"  right end: share of points labelled {r[right, 4].mean():.3f}, served {r[right, 5].mean():.3f}")
    print(f"  right end: reach along the knife from the graspable end, percentiles {PERCENTILES}")
    print("    label ", np.percentile(r[right, 6], PERCENTILES).round(2))
    print("    served", np.nanpercentile(r[right, 7], PERCENTILES).round(2))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shapes", type=int, default=150)
    parser.add_argument("--served", type=Path, help="also set these weights' served labels against the real knives' patches")
    args = parser.parse_args()
    real = real_profiles()
    if real is None:
        print(f"no real knives at {DEFAULT_ROOT}")
    else:
        report("real (shared/realdata)", real)
        if args.served:
            served_against_patches(args.served)
    report("generated", generated_profiles(args.shapes))


if __name__ == "__main__":
    main()
