"""Client protocols: what a robot's software really sends, made from a labelled object.

Synthetic test objects are dense, clean, complete and in the unit sphere; a robot sends a cloud
in its own frame and units, often one camera's view, sometimes a few hundred points or the cells
of a voxel map. Each protocol turns an object (a dense surface sample in metres, z up, resting
as built) into the cloud a client would send, with its labels and the ``orientation`` it would
ask for. The evaluation scores the live inference path on these clouds, and the training draws
the same transforms (``model.data.dataset.perturb_shape``), so both mean the same thing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from model.data.augment import random_rotation, visible_from

PROTOCOLS = ("tabletop", "single_view", "sparse", "voxel", "any_pose")
ELEVATION_DEG = (25.0, 65.0)  # a camera looking down at a table, as robots mount them
NOISE_OF_DIAGONAL = 0.004  # depth-sensor noise, as a share of the bounding-box diagonal
SPARSE_POINTS = (300, 1000)
VOXEL_CELLS = 32
VOXEL_BAND = (0.6, 0.9)  # a fused map's band around the surface, in cell widths (training only)


@dataclass(frozen=True)
class ClientCloud:
    """A cloud as a client sends it: points in its own frame and units, labels, orientation."""

    points: np.ndarray  # (N, 3) float64
    labels: np.ndarray  # (N,) uint8
    orientation: str  # "up" or "any", what the client asks the service for


def yaw_rotation(rng: np.random.Generator) -> np.ndarray:
    return random_rotation(rng, "up")


def tabletop(points: np.ndarray, labels: np.ndarray, rng: np.random.Generator) -> ClientCloud:
    """At rest on a table, z up: a random yaw, metres or millimetres, anywhere within a metre."""
    rotated = points @ yaw_rotation(rng).T
    units = 1000.0 if rng.random() < 0.5 else 1.0
    offset = rng.uniform(-1.0, 1.0, 3)
    return ClientCloud((rotated + offset) * units, labels, "up")


def camera_view(points: np.ndarray, rng: np.random.Generator, elevation_deg: tuple[float, float] = ELEVATION_DEG) -> np.ndarray:
    """Indices of the points one camera above the table sees (hidden-point removal), from an
    elevation drawn in ``elevation_deg`` and any azimuth, at three object radii."""
    centre = points.mean(axis=0)
    radius = float(np.linalg.norm(points - centre, axis=1).max())
    elevation = np.radians(rng.uniform(*elevation_deg))
    azimuth = rng.uniform(0.0, 2.0 * np.pi)
    direction = np.array([np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)])
    return visible_from(points, centre + 3.0 * radius * direction)


def sensor_noise(points: np.ndarray, rng: np.random.Generator, share: float = NOISE_OF_DIAGONAL) -> np.ndarray:
    """Gaussian noise with a sigma of ``share`` of the bounding-box diagonal."""
    diagonal = float(np.linalg.norm(np.ptp(points, axis=0)))
    return points + rng.normal(0.0, share * diagonal, points.shape)


def single_view(points: np.ndarray, labels: np.ndarray, rng: np.random.Generator) -> ClientCloud:
    """``tabletop``, then only what one depth camera above the table sees, with sensor noise."""
    keep = camera_view(points, rng)
    seen = sensor_noise(points[keep], rng)
    return tabletop(seen, labels[keep], rng)


def subsample(
    points: np.ndarray, labels: np.ndarray, rng: np.random.Generator, count: tuple[int, int] = SPARSE_POINTS
) -> tuple[np.ndarray, np.ndarray]:
    """A random ``count[0]``-``count[1]`` of the points, in their order, with their labels."""
    n = min(int(rng.integers(count[0], count[1] + 1)), len(points))
    keep = np.sort(rng.choice(len(points), n, replace=False))
    return points[keep], labels[keep]


def sparse(points: np.ndarray, labels: np.ndarray, rng: np.random.Generator, count: tuple[int, int] = SPARSE_POINTS) -> ClientCloud:
    """``tabletop`` with only 300-1,000 of the points (a far or coarse sensor)."""
    return tabletop(*subsample(points, labels, rng, count), rng)


def _cell_keys(cells: np.ndarray, width: int) -> np.ndarray:
    """One integer per (i, j, k) cell of a ``width``-wide grid, so cells are found unique fast."""
    return (cells[:, 0] * width + cells[:, 1]) * width + cells[:, 2]


def _key_cells(keys: np.ndarray, width: int) -> np.ndarray:
    """The (i, j, k) cells of ``_cell_keys``."""
    return np.stack([keys // (width * width), (keys // width) % width, keys % width], axis=1)


def voxelize(
    points: np.ndarray, labels: np.ndarray, rng: np.random.Generator, cells: int = VOXEL_CELLS, band: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """The centres of the occupied cells of a ``cells``-wide cubic grid over the object, jittered
    within their cell, each labelled by the majority of the points inside it (graspable on a tie:
    a voxel map marks a cell graspable when any of it is).

    With ``band`` > 0 a cell is occupied when its centre lies within ``band`` cell widths of the
    surface, as a fused map (a TSDF's truncation band, a conservative voxeliser) marks it: a blade
    thinner than a cell then fills two cells, as thick as its handle, which is how real voxel maps
    show knives. Each such cell takes its nearest point's label.
    """
    low = points.min(axis=0)
    size = float(np.ptp(points, axis=0).max()) / cells
    cell = np.minimum(((points - low) / size).astype(np.int64), cells - 1)
    occupied, inverse = np.unique(_cell_keys(cell, cells), return_inverse=True)
    centre_cells = _key_cells(occupied, cells)
    if band > 0.0:  # every cell within reach of an occupied one is a candidate, kept by its distance
        reach = int(np.ceil(band))
        steps = np.arange(-reach, reach + 1)
        offsets = np.stack(np.meshgrid(steps, steps, steps, indexing="ij"), axis=-1).reshape(-1, 3)
        wide = cells + 2 * reach  # the grid grown by the reach on every side, so keys stay >= 0
        near = np.unique(_cell_keys((centre_cells[:, None, :] + offsets + reach).reshape(-1, 3), wide))
        candidates = _key_cells(near, wide) - reach
        distance, nearest = cKDTree(points).query(low + (candidates + 0.5) * size)
        inside = distance <= band * size
        centre_cells, cell_labels = candidates[inside], labels[nearest[inside]]
    else:
        share = np.bincount(inverse, weights=labels.astype(np.float64)) / np.bincount(inverse)
        cell_labels = (share >= 0.5).astype(np.uint8)
    centres = low + (centre_cells + 0.5 + rng.uniform(-0.5, 0.5, centre_cells.shape)) * size
    return centres, cell_labels


def voxel(points: np.ndarray, labels: np.ndarray, rng: np.random.Generator) -> ClientCloud:
    """``tabletop`` on the jittered centres of a 32-cell voxel grid's occupied cells."""
    return tabletop(*voxelize(points, labels, rng), rng)


def any_pose(points: np.ndarray, labels: np.ndarray, rng: np.random.Generator) -> ClientCloud:
    """Any rotation, metres or millimetres, anywhere: the client asks for ``orientation=any``."""
    rotated = points @ random_rotation(rng, "so3").T
    cloud = tabletop(rotated, labels, rng)
    return ClientCloud(cloud.points, cloud.labels, "any")


def voxel_view(points: np.ndarray, labels: np.ndarray, rng: np.random.Generator) -> ClientCloud:
    """``single_view`` of a 32-cell voxel map: a camera's view of a coarse object, a few hundred
    points on a grid (what ``single_view`` sends for a real voxel object; training only)."""
    return single_view(*voxelize(points, labels, rng), rng)


def sparse_view(points: np.ndarray, labels: np.ndarray, rng: np.random.Generator) -> ClientCloud:
    """``single_view`` of a 300-1,000-point sample: a far camera's view, 100-500 points (training only)."""
    return single_view(*subsample(points, labels, rng), rng)


def voxel_band(points: np.ndarray, labels: np.ndarray, rng: np.random.Generator) -> ClientCloud:
    """``voxel`` from a fused map: cells within ``VOXEL_BAND`` cell widths of the surface are
    occupied (``voxelize`` with a band), so thin parts fill two cells and a knife's blade is as
    thick as its handle (training only)."""
    return tabletop(*voxelize(points, labels, rng, band=float(rng.uniform(*VOXEL_BAND))), rng)


TRANSFORMS = {"tabletop": tabletop, "single_view": single_view, "sparse": sparse, "voxel": voxel, "any_pose": any_pose}
# the protocols composed or varied, for training: a single view of an object that is already
# coarse, a voxel map fused with a band
TRAINING_TRANSFORMS = {**TRANSFORMS, "voxel_view": voxel_view, "sparse_view": sparse_view, "voxel_band": voxel_band}


def client_cloud(protocol: str, points: np.ndarray, labels: np.ndarray, rng: np.random.Generator) -> ClientCloud:
    """The cloud a client following ``protocol`` sends for an object sampled as ``points``."""
    if protocol not in TRAINING_TRANSFORMS:
        raise ValueError(f"unknown protocol {protocol!r}; choose from {list(TRAINING_TRANSFORMS)}")
    return TRAINING_TRANSFORMS[protocol](np.asarray(points, dtype=np.float64), np.asarray(labels, dtype=np.uint8), rng)


def end_correct(predicted: np.ndarray, truth: np.ndarray, points: np.ndarray) -> bool:
    """Whether the predicted graspable part is on the right end or side of the object.

    One wrong end costs half the IoU (a knife's handle called at the blade's tip), and the IoU
    does not say which error it was. The predicted part is on the right end when its centroid
    lies on the same side of the object's centroid as the true part's (a positive dot product of
    the two offsets); predicting nothing graspable is never right. Objects whose true graspable
    part is centred on the object (no end to get wrong) count as right when anything is called.
    """
    predicted, truth = np.asarray(predicted, dtype=bool), np.asarray(truth, dtype=bool)
    if not predicted.any() or not truth.any():
        return bool(predicted.any() == truth.any())
    centre = points.mean(axis=0)
    true_offset = points[truth].mean(axis=0) - centre
    radius = float(np.linalg.norm(points - centre, axis=1).max())
    if np.linalg.norm(true_offset) < 0.05 * radius:
        return True
    return float((points[predicted].mean(axis=0) - centre) @ true_offset) > 0.0


def nearest_labels(points: np.ndarray, source: np.ndarray, source_labels: np.ndarray) -> np.ndarray:
    """Each point takes the label of its nearest source point (outliers, resampled clouds)."""
    return source_labels[cKDTree(source).query(points)[1]]
