"""How much of the graspable part a client's cloud still shows, and what the served IoU is then.

    python bench/visible_parts.py [--weights weights/graspseg_dgcnn.pt] [--data data] [--split val]
                                  [--protocol single_view] [--edges 0 5 20] [--classes mug knife]

One camera above the table often sees a mug's handle edge-on or not at all. When a handful of
handle points is left in the sent cloud, the graspable part's IoU is 0 or 100, whatever the
network does. A camera's view of one real voxel mug keeps about 400-600 points, so one or two
handle cells can be all that is left. This script sends every object of the split (and the real
objects of ``../shared/realdata``, when present) as ``--protocol`` sends them, through the served
path (``model.evaluation.protocols.sent_objects``, the clouds `graspseg-evaluate --protocols`
scores). It groups the objects by how many graspable points the sent cloud holds, and prints
each group's share and mIoU. It also prints the class's mIoU over the objects that show more
than the second edge: what the class scores where a graspable part is there to be found.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from model.classes import CLASSES, resolve_class
from model.data.dataset import load_split
from model.data.protocols import PROTOCOLS
from model.data.realdata import DEFAULT_ROOT
from model.evaluation.protocols import LabelledObject, real_objects, sent_objects, synthetic_objects
from model.inference import Segmenter
from model.metrics import object_iou
from model.weights import DEFAULT_WEIGHTS


def bucket_names(edges: list[int]) -> list[str]:
    """Labels of the groups that ``np.digitize(counts, edges, right=True)`` gives: with edges
    0, 5, 20 the groups hold 0, 1-5, 6-20 and over 20 visible graspable points."""
    names, low = [], 0
    for edge in edges:
        names.append(f"{edge}" if edge == low else f"{low}-{edge}")
        low = edge + 1
    return [*names, f"over {edges[-1]}"]


def visible_table(
    segmenter: Segmenter, groups: dict[str, list[LabelledObject]], protocol: str, edges: list[int], classes: list[int]
) -> str:
    """A Markdown table, one row per group and class: objects; per bucket of visible graspable
    points, the share of objects (%) and their mIoU; the class mIoU; and its mIoU over the
    objects above ``edges[1]``."""
    names = bucket_names(edges)
    head = "| objects | class | sent | " + " | ".join(f"{n}: share, mIoU" for n in names)
    lines = [head + f" | mIoU | mIoU above {edges[1]} |", "|---" * (len(names) + 5) + "|"]
    for group, objects in groups.items():
        chosen = [o for o in objects if o.class_id in classes]
        visible, ious, class_ids = [], [], []
        for obj, cloud, seg in sent_objects(segmenter, chosen, protocol):
            visible.append(int(cloud.labels.sum()))
            ious.append(100.0 * object_iou(seg.labels, cloud.labels).mean)
            class_ids.append(obj.class_id)
        bucket = np.digitize(np.array(visible), edges, right=True)
        iou, cid = np.array(ious), np.array(class_ids)
        for c in CLASSES:
            ours = cid == c.id
            if not ours.any():
                continue
            cells = []
            for b in range(len(names)):
                inside = ours & (bucket == b)
                cells.append(f"{100.0 * inside.sum() / ours.sum():.0f} %, " + (f"{iou[inside].mean():.2f}" if inside.any() else "–"))
            shown = ours & (bucket > 1)
            above = f"{iou[shown].mean():.2f}" if shown.any() else "–"
            lines.append(f"| {group} | {c.name} | {ours.sum()} | " + " | ".join(cells) + f" | {iou[ours].mean():.2f} | {above} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS)
    parser.add_argument("--data", type=Path, default=Path("data"))
    parser.add_argument("--split", default="val", help="a split file under --data (tune on val, never on test)")
    parser.add_argument("--protocol", default="single_view", choices=PROTOCOLS)
    parser.add_argument("--edges", type=int, nargs="+", default=[0, 5, 20], help="upper ends of the groups, ascending")
    parser.add_argument("--classes", nargs="+", default=["mug", "knife"])
    parser.add_argument("--realdata", type=Path, default=DEFAULT_ROOT)
    args = parser.parse_args(argv)
    if len(args.edges) < 2 or sorted(set(args.edges)) != args.edges or args.edges[0] < 0:
        parser.error("--edges: at least two different counts, ascending, from 0")
    segmenter = Segmenter.from_file(args.weights)
    groups = {f"synthetic {args.split}": list(synthetic_objects(load_split(args.data / f"{args.split}.npz")))}
    real = real_objects(args.realdata)
    if real:
        groups["real (shared/realdata)"] = real
    classes = [resolve_class(c).id for c in args.classes]
    print(f"weights {args.weights} sha256 {segmenter.card.sha256[:16]}…, protocol {args.protocol}, served")
    print(visible_table(segmenter, groups, args.protocol, args.edges, classes))


if __name__ == "__main__":
    main()
