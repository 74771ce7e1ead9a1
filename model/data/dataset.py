"""The data set files: build them from a seed, write them as npz, read them back.

Shapes are addressed by (class, index) -> seed, so any single shape, and every perturbed
variant of it, can be rebuilt from its recorded seed without the files.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from model.classes import CLASSES, NUM_CLASSES
from model.data import augment, protocols
from model.data.generate import POINTS_PER_SHAPE, build_parts, combine, sample_shape
from model.geometry.normalize import normalize_points
from model.geometry.resample import resample

SPLITS = ("train", "val", "test")
SPLIT_FRACTIONS = (0.70, 0.15, 0.15)
VARIANTS = ("noise_0.01", "noise_0.02", "uneven_density", "partial_view", "so3")
DENSE_SAMPLES = 8192
# clouds as clients send them (model.data.protocols), for training; resampled as the service does
SENSOR_KINDS = ("single_view", "sparse", "voxel", "voxel_view", "sparse_view", "voxel_band")
# what fills a sensor cloud up to 2,048 points in training; the export writes it into the card
TRAINING_UPSAMPLE = "interpolate"
OUTLIER_SHARE = 0.01  # at most this share of a single view's points are stray returns
VIEW_KINDS = ("single_view", "voxel_view", "sparse_view")  # the kinds one camera sees, stray returns and all


@dataclass
class Split:
    """Arrays of one split, shape-major."""

    points: np.ndarray  # (S, N, 3) float32
    labels: np.ndarray  # (S, N) uint8 graspable flags
    class_ids: np.ndarray  # (S,) uint8
    seeds: np.ndarray  # (S,) int64
    scales: np.ndarray  # (S,) float32
    params: list[dict]

    def __len__(self) -> int:
        return len(self.class_ids)

    def take(self, keep: np.ndarray) -> Split:
        """The shapes at indices ``keep``, in that order (a report's or an analysis's subset)."""
        return Split(
            self.points[keep],
            self.labels[keep],
            self.class_ids[keep],
            self.seeds[keep],
            self.scales[keep],
            [self.params[i] for i in keep],
        )

    def fingerprint(self) -> str:
        """A short hash of the points and labels, for cache file names: caches are keyed by what
        they were computed from, so a changed generator can never reuse a stale one."""
        digest = hashlib.sha1(np.ascontiguousarray(self.points).tobytes())
        digest.update(np.ascontiguousarray(self.labels).tobytes())
        return digest.hexdigest()[:10]


def shape_seed(dataset_seed: int, class_id: int, index: int) -> int:
    return dataset_seed * 1_000_003 + class_id * 10_007 + index


def split_assignment(dataset_seed: int, per_class: int) -> dict[str, list[tuple[int, int]]]:
    """(class, index) pairs per split: 70/15/15 within each class, so every split is balanced."""
    rng = np.random.default_rng(dataset_seed)
    out: dict[str, list[tuple[int, int]]] = {s: [] for s in SPLITS}
    n_train = round(per_class * SPLIT_FRACTIONS[0])
    n_val = round(per_class * SPLIT_FRACTIONS[1])
    if n_val < 1 or per_class - n_train - n_val < 1:
        raise ValueError(f"per_class={per_class} leaves the validation or test split empty; use at least 7")
    for cls in range(NUM_CLASSES):
        order = rng.permutation(per_class)
        out["train"] += [(cls, int(i)) for i in order[:n_train]]
        out["val"] += [(cls, int(i)) for i in order[n_train : n_train + n_val]]
        out["test"] += [(cls, int(i)) for i in order[n_train + n_val :]]
    return out


def _pack(shapes: list, seeds: list[int]) -> Split:
    return Split(
        points=np.stack([s.points for s in shapes]).astype(np.float32),
        labels=np.stack([s.labels for s in shapes]).astype(np.uint8),
        class_ids=np.array([s.class_id for s in shapes], dtype=np.uint8),
        seeds=np.array(seeds, dtype=np.int64),
        scales=np.array([s.scale for s in shapes], dtype=np.float32),
        params=[s.params for s in shapes],
    )


def save_split(split: Split, path: Path) -> None:
    """Compressed npz; params go in as one JSON string so no pickling is ever needed to load."""
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        path,
        points=split.points,
        labels=split.labels,
        class_ids=split.class_ids,
        seeds=split.seeds,
        scales=split.scales,
        params=np.array(json.dumps(split.params, sort_keys=True)),
    )


def load_split(path: Path) -> Split:
    with np.load(path, allow_pickle=False) as z:
        return Split(
            points=z["points"],
            labels=z["labels"],
            class_ids=z["class_ids"],
            seeds=z["seeds"],
            scales=z["scales"],
            params=json.loads(str(z["params"])),
        )


def make_variant(name: str, split: Split, seed: int = 1234) -> Split:
    """A deterministic perturbed copy of a split (the robustness test sets)."""
    if name not in VARIANTS:
        raise ValueError(f"unknown variant {name!r}; choose from {VARIANTS}")
    rng = np.random.default_rng(seed + VARIANTS.index(name))
    points, labels = [], []
    for i in range(len(split)):
        pts, lab = perturb_shape(name, split.points[i], split.labels[i], int(split.class_ids[i]), int(split.seeds[i]), rng)
        points.append(pts)
        labels.append(lab)
    return Split(
        points=np.stack(points).astype(np.float32),
        labels=np.stack(labels).astype(np.uint8),
        class_ids=split.class_ids.copy(),
        seeds=split.seeds.copy(),
        scales=split.scales.copy(),
        params=split.params,
    )


def perturb_shape(
    name: str, points: np.ndarray, labels: np.ndarray, class_id: int, seed: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """One shape's perturbed cloud and labels: a test variant, or ``"resample"`` (a fresh uniform
    draw of the surface), shared by the test sets and the training augmentation so both mean
    the same thing.

    Noise and pose act on the stored points; uneven density, partial view and resample need more
    surface than 2,048 points give, so they draw from the shape's mesh, rebuilt from its seed.
    """
    if name.startswith("noise_"):
        return augment.jitter(points, rng, sigma=float(name.split("_")[1]), clip=1.0), labels
    if name == "so3":
        return augment.rotate(points, augment.random_rotation(rng, "so3")), labels
    if name not in ("uneven_density", "partial_view", "resample", *SENSOR_KINDS):
        raise ValueError(f"unknown perturbation {name!r}; choose from {VARIANTS + ('resample', *SENSOR_KINDS)}")
    dense, dense_lab = dense_sample(class_id, seed)
    if name in SENSOR_KINDS:
        return sensor_cloud(name, dense, dense_lab, rng)
    if name == "uneven_density":
        keep = augment.thin_by_density(dense, POINTS_PER_SHAPE, rng)
    elif name == "partial_view":
        visible = augment.visible_from(dense, augment.random_camera(rng))
        keep = rng.choice(visible, POINTS_PER_SHAPE, replace=len(visible) < POINTS_PER_SHAPE)
    else:
        keep = np.sort(rng.choice(len(dense), POINTS_PER_SHAPE, replace=False))
    pts, _, _ = normalize_points(dense[keep])
    return pts, dense_lab[keep]


def with_outliers(points: np.ndarray, labels: np.ndarray, rng: np.random.Generator, share: float = OUTLIER_SHARE):
    """Up to ``share`` more points scattered in the bounding box grown by a tenth, each taking its
    nearest surface point's label: the stray returns a depth sensor gives at edges."""
    count = int(rng.integers(0, int(share * len(points)) + 1))
    if count == 0:
        return points, labels
    low, high = points.min(axis=0), points.max(axis=0)
    margin = 0.1 * (high - low)
    stray = rng.uniform(low - margin, high + margin, (count, 3))
    return np.vstack([points, stray]), np.concatenate([labels, protocols.nearest_labels(stray, points, labels)])


def sensor_cloud(kind: str, dense: np.ndarray, dense_labels: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A client protocol's cloud (``model.data.protocols``) made from a dense surface sample, then
    filled up to the network's count and normalised as the service does for weights whose card
    says ``upsample: interpolate``, so training sees a sparse upload as the network is served it."""
    cloud = protocols.client_cloud(kind, dense, dense_labels, rng)
    points, labels = cloud.points, cloud.labels
    if kind in VIEW_KINDS:
        points, labels = with_outliers(points, labels, rng)
    sampled, source = resample(points, POINTS_PER_SHAPE, TRAINING_UPSAMPLE)
    unit, _, _ = normalize_points(sampled)
    return unit, labels[source]


def dense_sample(class_id: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    surface = combine(build_parts(class_id, seed)[0])
    pts, faces = trimesh.sample.sample_surface(surface.mesh, DENSE_SAMPLES, seed=seed + 1)
    return pts, surface.face_labels[faces]


def build_dataset(out_dir: Path, seed: int = 0, per_class: int = 200, variants: bool = True) -> dict:
    """Write train/val/test (and the test variants) and return a summary for the closing note."""
    started = time.perf_counter()
    assignment = split_assignment(seed, per_class)
    summary: dict = {"seed": seed, "per_class": per_class, "splits": {}}
    joins: list[tuple[int, float, bool]] = []  # per shape: class, hidden area share, joined
    for split_name in SPLITS:
        pairs = assignment[split_name]
        seeds = [shape_seed(seed, c, i) for c, i in pairs]
        shapes = [sample_shape(c, s) for (c, _), s in tqdm(list(zip(pairs, seeds)), desc=split_name, unit="shape")]
        split = _pack(shapes, seeds)
        save_split(split, out_dir / f"{split_name}.npz")
        summary["splits"][split_name] = len(split)
        joins += [(shape.class_id, shape.hidden_share, shape.joined) for shape in shapes]
        if split_name == "test" and variants:
            for name in tqdm(VARIANTS, desc="test variants", unit="variant"):
                save_split(make_variant(name, split), out_dir / f"test_{name}.npz")
    summary["seconds"] = round(time.perf_counter() - started, 1)
    # what joining the parts left out (model.data.generate.combine), for the README's data table
    summary["hidden_area_share"] = {c.name: round(float(np.mean([hidden for cls, hidden, _ in joins if cls == c.id])), 4) for c in CLASSES}
    summary["parts_not_joined"] = sum(not joined for _, _, joined in joins)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def graspable_share_table(split: Split) -> list[tuple[str, float, float, float]]:
    """(class, mean, min, max) share of graspable points per shape, for the README."""
    shares = split.labels.mean(axis=1)
    rows = []
    for cls in CLASSES:
        s = shares[split.class_ids == cls.id]
        rows.append((cls.name, float(s.mean()), float(s.min()), float(s.max())))
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Generate the synthetic grasp data set.")
    parser.add_argument("--out", type=Path, default=Path("data"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--per-class", type=int, default=200)
    parser.add_argument("--no-variants", action="store_true", help="skip the perturbed test copies")
    args = parser.parse_args(argv)
    summary = build_dataset(args.out, args.seed, args.per_class, variants=not args.no_variants)
    print(json.dumps(summary))
    train = load_split(args.out / "train.npz")
    print("| class | mean graspable share | min | max |\n|---|---|---|---|")
    for name, mean, lo, hi in graspable_share_table(train):
        print(f"| {name} | {mean:.3f} | {lo:.3f} | {hi:.3f} |")


if __name__ == "__main__":
    main()
