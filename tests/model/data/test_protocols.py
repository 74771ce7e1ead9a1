"""The client protocols on toy clouds, and the end-accuracy metric on hand-made cases."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from model.data.protocols import (
    PROTOCOLS,
    camera_view,
    client_cloud,
    end_correct,
    sparse,
    sparse_view,
    tabletop,
    voxel_band,
    voxel_view,
    voxelize,
)


def sphere(n: int = 4000, seed: int = 0) -> np.ndarray:
    p = np.random.default_rng(seed).normal(size=(n, 3))
    return 0.05 * p / np.linalg.norm(p, axis=1, keepdims=True)  # a 10 cm ball's surface, metres


def test_tabletop_only_moves_turns_about_z_and_rescales():
    points = sphere()
    labels = (points[:, 2] > 0).astype(np.uint8)
    cloud = tabletop(points, labels, np.random.default_rng(1))
    assert cloud.orientation == "up" and np.array_equal(cloud.labels, labels)
    scale = np.ptp(cloud.points[:, 2]) / np.ptp(points[:, 2])
    assert scale == pytest.approx(1.0) or scale == pytest.approx(1000.0)
    # heights keep their order (no tilt), and distances keep their ratios (a rigid move and a unit)
    back = (cloud.points - cloud.points.mean(axis=0)) / scale
    np.testing.assert_allclose(back[:, 2], points[:, 2] - points[:, 2].mean(), atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(back, axis=1), np.linalg.norm(points - points.mean(axis=0), axis=1), atol=1e-9)


def test_a_camera_above_sees_the_top_and_not_the_underside():
    points = sphere(6000)
    for seed in range(5):
        keep = camera_view(points, np.random.default_rng(seed))
        seen = points[keep]
        assert 0.2 * len(points) < len(keep) < 0.6 * len(points)  # about the half facing it
        # from 3 radii at 25 degrees or more the limb reaches 45.5 degrees below the equator, no further
        assert (seen[:, 2] > -0.05 * np.sin(np.radians(47))).all()
        assert np.mean(seen[:, 2] > 0) > 0.6 and seen[:, 2].mean() > 0.2 * 0.05  # mostly the upper half


def test_single_view_removes_hidden_points_and_adds_noise():
    points = sphere(6000)
    labels = np.zeros(len(points), dtype=np.uint8)
    cloud = client_cloud("single_view", points, labels, np.random.default_rng(3))
    assert len(cloud.points) < 0.6 * len(points) and len(cloud.labels) == len(cloud.points)


@pytest.mark.parametrize("seed", range(4))
def test_sparse_sends_as_many_points_as_asked(seed):
    points = sphere()
    cloud = sparse(points, np.zeros(len(points), np.uint8), np.random.default_rng(seed))
    assert 300 <= len(cloud.points) <= 1000
    few = sparse(points, np.zeros(len(points), np.uint8), np.random.default_rng(seed), count=(50, 50))
    assert len(few.points) == 50


def test_voxel_centres_lie_inside_the_grid_one_per_occupied_cell():
    points = sphere(20000)
    labels = (points[:, 0] > 0).astype(np.uint8)
    centres, cell_labels = voxelize(points, labels, np.random.default_rng(0), cells=32)
    low, size = points.min(axis=0), np.ptp(points, axis=0).max() / 32
    cells = np.floor((centres - low) / size).astype(int)
    assert (cells >= 0).all() and (cells < 32).all()
    assert len(np.unique(cells, axis=0)) == len(centres)  # one point per occupied cell
    occupied = np.unique(np.minimum(((points - low) / size).astype(int), 31), axis=0)
    assert len(occupied) == len(centres)
    assert np.mean(cell_labels == (centres[:, 0] > 0)) > 0.97  # labels follow their cell's points


def plate(cells_thick: float, n: int = 20000, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Both faces of a 10 cm square plate ``cells_thick`` of a 32-cell grid's cell thick, its
    left half labelled 1: a knife's blade as far as voxels are concerned."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, 0.1, (n, 2))
    z = np.where(rng.random(n) < 0.5, 0.0, cells_thick * 0.1 / 32) + 0.0123  # off the grid's lines
    return np.column_stack([xy, z]), (xy[:, 0] < 0.05).astype(np.uint8)


@pytest.mark.parametrize("band", [0.6, 0.9])
def test_a_fused_voxel_map_makes_a_thin_plate_two_cells_thick(band):
    points, labels = plate(0.3)
    low, size = points.min(axis=0), np.ptp(points, axis=0).max() / 32

    def layers(centres: np.ndarray) -> float:  # mean occupied cells per (x, y) column
        cells = np.floor((centres - low) / size).astype(int)
        return float(np.unique(cells[:, 0] * 100 + cells[:, 1], return_counts=True)[1].mean())

    assert layers(voxelize(points, labels, np.random.default_rng(0))[0]) < 1.5  # one cell: the plate is thinner
    centres, cell_labels = voxelize(points, labels, np.random.default_rng(0), band=band)
    assert 1.8 < layers(centres) <= 3.0
    # every occupied cell's centre is within the band of the surface, and cells take their side's label
    cells = np.floor((centres - low) / size).astype(int)
    assert (cells >= -1).all() and (cells <= 32).all()
    assert cKDTree(points).query(low + (cells + 0.5) * size)[0].max() <= band * size + 1e-12
    assert np.mean(cell_labels == (centres[:, 0] < 0.05)) > 0.97
    cloud = voxel_band(points, labels, np.random.default_rng(0))
    assert cloud.orientation == "up" and len(cloud.points) == len(cloud.labels) > 32 * 32


@pytest.mark.parametrize("seed", range(3))
def test_views_of_coarse_objects_see_one_side_of_a_voxel_map_or_a_sparse_sample(seed):
    points = sphere(20000)
    labels = (points[:, 0] > 0).astype(np.uint8)
    centres, _ = voxelize(points, labels, np.random.default_rng(seed))
    view = voxel_view(points, labels, np.random.default_rng(seed))
    # a camera sees about half of the occupied cells, not every one, and no more points than cells
    assert 0.2 * len(centres) < len(view.points) < 0.7 * len(centres)
    few = sparse_view(points, labels, np.random.default_rng(seed))
    assert 60 <= len(few.points) <= 700 and len(few.labels) == len(few.points)
    assert client_cloud("voxel_view", points, labels, np.random.default_rng(seed)).orientation == "up"


def test_any_pose_asks_for_orientation_any_and_every_protocol_keeps_labels_aligned():
    points = sphere()
    labels = (points[:, 2] > 0.03).astype(np.uint8)
    for protocol in PROTOCOLS:
        cloud = client_cloud(protocol, points, labels, np.random.default_rng(0))
        assert len(cloud.points) == len(cloud.labels) and cloud.orientation == ("any" if protocol == "any_pose" else "up")
    with pytest.raises(ValueError, match="unknown protocol"):
        client_cloud("lidar", points, labels, np.random.default_rng(0))


def test_end_accuracy_on_hand_made_knives():
    x = np.linspace(-1.0, 1.0, 200)
    points = np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=1)
    handle = x < -0.4  # the handle is the left end
    assert end_correct(handle, handle, points)
    assert end_correct(x < -0.8, handle, points)  # part of the right end: still the right end
    assert not end_correct(x > 0.4, handle, points)  # the blade's tip called handle
    assert not end_correct(np.zeros_like(handle), handle, points)  # nothing called graspable
    assert end_correct(np.zeros_like(handle), np.zeros_like(handle), points)
