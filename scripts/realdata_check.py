"""Transfer check on real objects: mIoU of exported weights on ../shared/realdata/ (if present).

    python scripts/realdata_check.py [--weights weights/graspseg_dgcnn.pt] [--root ../shared/realdata]

The real objects are research-only and never enter the repository: this script reads them in
place and prints a table. Their voxel grids have axes of their own, so the score is given for
each choice of grid axis as "up", next to the floor of answering "nothing is graspable".
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from model.classes import resolve_class
from model.inference import Segmenter
from model.metrics import object_iou

FILES = {"mug": "mug_point_cloud_models_and_grasp_affordance.uint8.npz", "knife": "knife_point_cloud_models_and_grasp_affordance.uint8.npz"}


def voxels_to_points(grid: np.ndarray, grasp: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Occupied voxel centres jittered inside their voxel, labelled by the affordance grid."""
    idx = np.argwhere(grid > 0)
    points = idx + rng.uniform(-0.5, 0.5, idx.shape)
    return points.astype(np.float32), grasp[tuple(idx.T)].astype(np.uint8)


def up_axis(points: np.ndarray, axis: int) -> np.ndarray:
    """Reorder axes so that grid axis ``axis`` becomes z."""
    order = [a for a in range(3) if a != axis] + [axis]
    return points[:, order]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", type=Path, default=Path("weights/graspseg_dgcnn.pt"))
    parser.add_argument("--root", type=Path, default=Path(__file__).resolve().parents[2] / "shared" / "realdata")
    args = parser.parse_args(argv)
    folder = args.root / "grasp-voxels"
    if not folder.exists():
        print(f"skipped: {folder} does not exist (the real objects are not part of the repository)")
        return 0
    segmenter = Segmenter.from_file(args.weights)
    print(f"weights {args.weights} sha256 {segmenter.card['sha256']}")
    print("| class | objects | up axis | mIoU | graspable IoU | floor (nothing graspable) |")
    print("|---|---|---|---|---|---|")
    for name, file in FILES.items():
        with np.load(folder / file) as z:
            grids = z[f"{name}_point_cloud_models"]
            grasps = z[f"{name}_point_cloud_grasp_affordance"]
        cls = resolve_class(name)
        for axis in range(3):
            rng = np.random.default_rng(0)
            ious, gious, floors = [], [], []
            for grid, grasp in zip(grids, grasps):
                pts, lab = voxels_to_points(grid, grasp, rng)
                seg = segmenter.segment(up_axis(pts, axis), cls.id)
                iou = object_iou(seg.labels, lab)
                ious.append(iou.mean)
                gious.append(iou.graspable)
                floors.append(object_iou(np.zeros_like(lab), lab).mean)
            print(
                f"| {name} | {len(ious)} | grid axis {axis} | {100 * np.mean(ious):.2f} | {100 * np.mean(gious):.2f} "
                f"| {100 * np.mean(floors):.2f} |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
