import numpy as np
import pytest

from model.geometry.normalize import normalize_points
from model.geometry.resample import (
    INTERPOLATE_NEIGHBOURS,
    INTERPOLATE_REACH,
    nearest_neighbours,
    nearest_sampled,
    resample,
    resample_indices,
)


def test_resample_counts_and_determinism():
    for n in (100, 2048, 200_000):
        idx = resample_indices(n, 2048)
        assert len(idx) == 2048 and idx.max() < n
        assert np.array_equal(idx, resample_indices(n, 2048))
    assert set(resample_indices(100, 2048)) == set(range(100))  # every small-upload point is used
    assert len(set(resample_indices(5000, 2048))) == 2048  # no repeats when there is enough


def test_repeat_fills_with_copies_and_interpolate_between_near_neighbours(rng):
    pts = rng.normal(size=(300, 3))
    copies, source = resample(pts, 2048, "repeat")
    assert np.array_equal(source, resample_indices(300, 2048)) and np.array_equal(copies, pts[source])
    filled, source = resample(pts, 2048, "interpolate")
    assert filled.shape == (2048, 3) and np.array_equal(filled[:300], pts) and np.array_equal(source[:300], np.arange(300))
    assert len(np.unique(filled, axis=0)) == 2048  # no copies left
    near = nearest_neighbours(pts, INTERPOLATE_NEIGHBOURS)
    for row in range(300, 2048):  # on a segment from its source towards one of its neighbours, at most half-way
        steps = filled[row] - pts[source[row]]
        towards = pts[near[source[row]]] - pts[source[row]]
        share = (towards @ steps) / (towards**2).sum(axis=1)
        on_segment = np.linalg.norm(share[:, None] * towards - steps, axis=1) < 1e-9
        assert on_segment.any() and 0 <= share[on_segment][0] <= INTERPOLATE_REACH
    bigger = rng.normal(size=(3000, 3))
    assert np.array_equal(resample(bigger, 2048, "interpolate")[0], resample(bigger, 2048, "repeat")[0])
    assert np.array_equal(resample(pts[:1], 16, "interpolate")[0], np.repeat(pts[:1], 16, axis=0))
    with pytest.raises(ValueError, match="choose from"):
        resample(pts, 2048, "nearest")


def test_interpolation_is_the_same_in_any_frame_even_on_a_lattice():
    """A voxel map's centres are equally far from many neighbours; the k-d tree would break those
    ties by its layout, so a cloud sent in millimetres, moved and turned would get other points."""
    lattice = np.argwhere(np.ones((5, 7, 4))).astype(np.float64) * 0.005
    turn = 1.1
    yaw = np.array([[np.cos(turn), -np.sin(turn), 0.0], [np.sin(turn), np.cos(turn), 0.0], [0.0, 0.0, 1.0]])
    moved = (lattice @ yaw.T + [0.4, -1.0, 0.2]) * 1000
    assert np.array_equal(nearest_neighbours(lattice, 8), nearest_neighbours(moved, 8))
    # inside the lattice: six neighbours a cell away, then two of the twelve at a diagonal, the lowest indices
    inner = int(np.flatnonzero((lattice == [0.01, 0.015, 0.01]).all(axis=1))[0])
    near = nearest_neighbours(lattice, 8)[inner]
    distance = np.linalg.norm(lattice - lattice[inner], axis=1)
    diagonal = np.flatnonzero(np.isclose(distance, 0.005 * np.sqrt(2)))
    assert np.allclose(distance[near], [0.005] * 6 + [0.005 * np.sqrt(2)] * 2) and list(near[6:]) == sorted(diagonal)[:2]
    a, _ = resample(lattice, 2048, "interpolate")
    b, _ = resample(moved, 2048, "interpolate")
    assert np.allclose((a @ yaw.T + [0.4, -1.0, 0.2]) * 1000, b, atol=1e-6)


def test_nearest_and_normalise(rng):
    pts = rng.normal(size=(500, 3)) * 10 + 3
    idx = resample_indices(500, 64)
    back = nearest_sampled(pts, pts[idx])
    assert np.array_equal(back[idx], np.arange(64))
    unit, centre, scale = normalize_points(pts)
    assert np.isclose(np.linalg.norm(unit, axis=1).max(), 1.0) and np.allclose(unit * scale + centre, pts, atol=1e-4)
    flat, _, s = normalize_points(np.ones((10, 3)))
    assert s == 1.0 and np.allclose(flat, 0)


def test_canonical_yaw_removes_any_rotation_about_z(rng):
    from model.data.augment import random_rotation, rotate
    from model.data.generate import sample_shape
    from model.geometry.normalize import canonical_yaw, to_network_frame

    shape = sample_shape(3, 2)  # a knife: clearly elongated
    base = to_network_frame(shape.points)
    for _ in range(5):
        turned = rotate(shape.points, random_rotation(rng, "up"))
        assert np.abs(to_network_frame(turned) - base).max() < 1e-4
    r = canonical_yaw(shape.points)
    assert np.allclose(r @ r.T, np.eye(3)) and np.isclose(np.linalg.det(r), 1.0) and np.allclose(r[2], [0, 0, 1])


def test_a_tie_group_larger_than_the_query_pool_is_widened_to_the_lowest_indices():
    """A point with more equally distant neighbours than the k-d tree query returns (a centre and
    40 points on a circle round it): the neighbours are still the lowest indices, in any frame."""
    turns = np.linspace(0.0, 2 * np.pi, 40, endpoint=False)
    circle = np.vstack([np.column_stack([np.cos(turns), np.sin(turns), np.zeros(40)]), [[0.0, 0.0, 0.0]]])
    assert list(nearest_neighbours(circle, 8, np.array([40]))[0]) == list(range(8))
    yaw = np.array([[np.cos(0.3), -np.sin(0.3), 0.0], [np.sin(0.3), np.cos(0.3), 0.0], [0.0, 0.0, 1.0]])
    assert list(nearest_neighbours(circle @ yaw.T * 1000 + 7, 8, np.array([40]))[0]) == list(range(8))


def test_fills_are_per_class_whole_counts():
    from model.geometry.resample import MAX_FILLS, Fills

    rule = Fills.parse("mug=4,0=2")
    assert rule.as_card() == {"bottle": 2, "mug": 4}
    assert Fills.from_card({"fills": {"counts": rule.as_card()}}) == rule
    assert Fills.from_card({}) is None and Fills.from_card({"fills": {"counts": {}}}) is None
    assert (rule.count(4), rule.count(0), rule.count(3)) == (4, 2, 1)  # uploads of any size: Segmenter.fill_count
    for bad, message in (("mug=0", "1 to"), (f"mug={MAX_FILLS + 1}", "1 to"), ("mug=2.5", "whole"), ("cup=2", "unknown"), ("mug", "NAME=")):
        with pytest.raises(ValueError, match=message):
            Fills.parse(bad)
