"""Transfer check on real objects: mIoU of exported weights on ../shared/realdata/ (if present).

    python scripts/realdata_check.py [--weights weights/graspseg_dgcnn.pt] [--root ../shared/realdata]

The real objects are research-only and never enter the repository: this script reads them in
place and prints a table. Their voxel grids have axes of their own, so the score is given for
each choice of grid axis as "up", and with the up axis left to the service (``orientation=any``),
next to the floor of answering "nothing is graspable", and the share of points called
graspable against the true share (a network that calls too much of a real knife its handle
shows here, whatever the IoU).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from model.classes import resolve_class
from model.data.realdata import DEFAULT_ROOT, iter_objects, up_axis
from model.inference import Segmenter
from model.metrics import object_iou


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", type=Path, default=Path("weights/graspseg_dgcnn.pt"))
    parser.add_argument("--root", type=Path, default=DEFAULT_ROOT)
    args = parser.parse_args(argv)
    folder = args.root / "grasp-voxels"
    if not folder.exists():
        print(f"skipped: {folder} does not exist (the real objects are not part of the repository)")
        return 0
    segmenter = Segmenter.from_file(args.weights)
    served = segmenter.smoothing.tag() if segmenter.smoothing else "none"
    print(f"weights {args.weights} sha256 {segmenter.card.sha256}, smoothing along the mesh: {served}")
    print("| class | objects | up axis | mIoU | graspable IoU | floor (nothing graspable) | graspable share called / true |")
    print("|---|---|---|---|---|---|---|")
    objects = list(iter_objects(args.root))
    for name in dict.fromkeys(n for n, _, _ in objects):
        cls = resolve_class(name)
        for axis in (0, 1, 2, "any"):
            ious, gious, floors, called, true = [], [], [], [], []
            for _, pts, lab in (o for o in objects if o[0] == name):
                if axis == "any":
                    seg = segmenter.segment(pts, cls.id, orientation="any")
                else:
                    seg = segmenter.segment(up_axis(pts, axis), cls.id)
                iou = object_iou(seg.labels, lab)
                ious.append(iou.mean)
                gious.append(iou.graspable)
                floors.append(object_iou(np.zeros_like(lab), lab).mean)
                called.append(np.mean(seg.labels))
                true.append(np.mean(lab))
            label = "found (orientation=any)" if axis == "any" else f"grid axis {axis}"
            print(
                f"| {name} | {len(ious)} | {label} | {100 * np.mean(ious):.2f} | {100 * np.mean(gious):.2f} | "
                f"{100 * np.mean(floors):.2f} | {100 * np.mean(called):.1f}% / {100 * np.mean(true):.1f}% |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
