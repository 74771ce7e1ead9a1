"""Render a PNG grid of generated objects per class, coloured by label, for a person to check."""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from model.classes import CLASSES, label_rgb  # noqa: E402


def label_colours(labels: np.ndarray) -> np.ndarray:
    """RGB in 0..1 per point from the class table's colours."""
    table = np.array([label_rgb(0), label_rgb(1)], dtype=np.float32) / 255.0
    return table[np.asarray(labels, dtype=np.int64)]


def draw_cloud(ax, points: np.ndarray, labels: np.ndarray, title: str = "", view=(20, -60)) -> None:
    """One 3-D scatter with equal axes; shared by the preview and the reports."""
    ax.scatter(points[:, 0], points[:, 1], points[:, 2], c=label_colours(labels), s=1.5, depthshade=False)
    lo, hi = points.min(axis=0), points.max(axis=0)
    mid, half = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.view_init(*view)
    ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=8)


def render_grid(clouds: list[list[tuple[np.ndarray, np.ndarray, str]]], out: Path, row_names: list[str]) -> None:
    """Rows of (points, labels, title) triples to one PNG."""
    rows, cols = len(clouds), max(len(r) for r in clouds)
    fig = plt.figure(figsize=(2.2 * cols, 2.2 * rows))
    for r, row in enumerate(clouds):
        for c, (pts, lab, title) in enumerate(row):
            ax = fig.add_subplot(rows, cols, r * cols + c + 1, projection="3d")
            draw_cloud(ax, pts, lab, title)
        fig.text(0.005, 1 - (r + 0.5) / rows, row_names[r], rotation=90, va="center", fontsize=10)
    fig.suptitle("graspable = red, not graspable = yellow", fontsize=10)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def render_predictions(weights: Path, split_path: Path, out: Path, per_class: int) -> None:
    """Prediction beside ground truth for the first test objects of each class."""
    from model.data.dataset import load_split
    from model.inference import Segmenter
    from model.metrics import object_iou

    segmenter = Segmenter.from_file(weights)
    split = load_split(split_path)
    rows = []
    for cls in CLASSES:
        row = []
        for s in np.flatnonzero(split.class_ids == cls.id)[:per_class]:
            pts, truth = split.points[s], split.labels[s]
            pred = segmenter.segment(pts, cls.id).labels
            row.append((pts, pred, f"predicted (IoU {100 * object_iou(pred, truth).mean:.1f})"))
            row.append((pts, truth, "ground truth"))
        rows.append(row)
    render_grid(rows, out, [c.name for c in CLASSES])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Preview generated objects (or predictions) as a PNG grid.")
    parser.add_argument("--out", type=Path, default=Path("docs/preview.png"))
    parser.add_argument("--per-class", type=int, default=6)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--weights", type=Path, help="render predictions of these weights beside ground truth")
    parser.add_argument("--split", type=Path, default=Path("data/test.npz"))
    args = parser.parse_args(argv)
    if args.weights:
        render_predictions(args.weights, args.split, args.out, max(1, args.per_class // 2))
        print(f"wrote {args.out}")
        return
    rows, names = preview_rows(args.per_class, args.seed)
    render_grid(rows, args.out, names)
    print(f"wrote {args.out}")


def preview_rows(per_class: int, seed: int = 0) -> tuple[list[list[tuple[np.ndarray, np.ndarray, str]]], list[str]]:
    """One row per class, or per sub-type (``style``) for the classes that have them, so a person
    can check every kind of object the generator makes."""
    from model.data.generate import build_parts, sample_shape

    rows, names = [], []
    for cls in CLASSES:
        base = seed * 100_000 + cls.id * 1000
        style = build_parts(cls.id, base)[1].get("style")
        if style is None:
            shapes = [sample_shape(cls.id, base + i) for i in range(per_class)]
            rows.append([(s.points, s.labels, f"{cls.name} {i}") for i, s in enumerate(shapes)])
            names.append(cls.name)
            continue
        by_style: dict[str, list[int]] = {}
        for i in range(60 * per_class):
            by_style.setdefault(build_parts(cls.id, base + i)[1]["style"], []).append(base + i)
        for style, seeds in sorted(by_style.items()):
            shapes = [sample_shape(cls.id, s) for s in seeds[:per_class]]
            rows.append([(s.points, s.labels, f"{style} {i}") for i, s in enumerate(shapes)])
            names.append(f"{cls.name}: {style}")
    return rows, names


if __name__ == "__main__":
    main()
