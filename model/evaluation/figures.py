"""The report's figures: box plots of per-object IoU (the paper's Fig. 3) and prediction
beside ground truth (Figs. 4 and 5). Point colours come from the class table's label colours."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from model.classes import CLASSES  # noqa: E402
from model.data.preview import render_grid  # noqa: E402
from model.metrics import SegmentationScores, object_iou  # noqa: E402

METHOD_COLOURS = ["#4c72b0", "#55a868", "#8172b2", "#c44e52", "#dd8452", "#937860"]


def _boxes(ax, data: list[np.ndarray], labels: list[str], title: str) -> None:
    parts = ax.boxplot([100.0 * d for d in data], patch_artist=True, widths=0.6, showfliers=True, flierprops={"markersize": 2})
    for patch, colour in zip(parts["boxes"], METHOD_COLOURS):
        patch.set_facecolor(colour)
        patch.set_alpha(0.75)
    wrapped = [label.replace(" (", "\n(", 1) for label in labels]
    ax.set_xticks(range(1, len(labels) + 1), wrapped, rotation=30, ha="right", fontsize=7)
    ax.set_ylabel("per-object IoU (%)")
    ax.set_ylim(0, 101)
    ax.set_title(title, fontsize=9)
    ax.grid(axis="y", alpha=0.3)


def box_plots(results: dict[str, SegmentationScores], out_dir: Path) -> list[Path]:
    """Per-class box plots (one panel per class) and one over all objects; method -> scores."""
    out_dir.mkdir(parents=True, exist_ok=True)
    labels = list(results)
    fig, axes = plt.subplots(2, 3, figsize=(13, 8), sharey=True)
    for ax, cls in zip(axes.ravel(), CLASSES):
        data = [s.per_object[s.class_ids == cls.id] for s in results.values()]
        _boxes(ax, data, labels, f"{cls.name} (graspable: {cls.graspable_part})")
    fig.suptitle("Per-object IoU on the synthetic test split, by class", fontsize=11)
    fig.tight_layout()
    per_class = out_dir / "boxplot_per_class.png"
    fig.savefig(per_class, dpi=100)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 5))
    _boxes(ax, [s.per_object for s in results.values()], labels, "Per-object IoU on the synthetic test split, all classes")
    fig.tight_layout()
    overall = out_dir / "boxplot_all.png"
    fig.savefig(overall, dpi=100)
    plt.close(fig)
    return [per_class, overall]


def prediction_grid(
    points: np.ndarray, truths: np.ndarray, preds: np.ndarray, class_ids: np.ndarray, out: Path, per_class: int, caption: str
) -> Path:
    """Rows per class: prediction then ground truth for the first ``per_class`` objects."""
    rows = []
    for cls in CLASSES:
        row = []
        for s in np.flatnonzero(class_ids == cls.id)[:per_class]:
            iou = 100 * object_iou(preds[s], truths[s]).mean
            row.append((points[s], preds[s], f"{caption}: predicted (IoU {iou:.1f})"))
            row.append((points[s], truths[s], "ground truth"))
        rows.append(row)
    render_grid(rows, out, [c.name for c in CLASSES])
    return out
