import numpy as np
import pytest
import trimesh

from model.classes import CLASSES
from model.data.generate import build_parts, combine, sample_shape


@pytest.mark.parametrize("class_id", range(6))
def test_both_parts_and_normalised(class_id):
    for seed in range(5):
        shape = sample_shape(class_id, seed)
        assert shape.points.shape == (2048, 3) and shape.points.dtype == np.float32
        assert set(np.unique(shape.labels)) == {0, 1}, (CLASSES[class_id].name, seed)
        radius = np.linalg.norm(shape.points, axis=1).max()
        assert radius == pytest.approx(1.0, abs=1e-5)
        assert np.allclose(shape.points.mean(axis=0), 0, atol=1e-5)


@pytest.mark.parametrize("class_id", range(6))
def test_points_lie_on_the_generating_surface(class_id):
    seed = 3
    shape = sample_shape(class_id, seed)
    mesh, _ = combine(build_parts(class_id, seed)[0])
    metres = shape.points.astype(np.float64) * shape.scale + shape.centre
    _, distance, _ = trimesh.proximity.closest_point_naive(mesh, metres[:200])
    assert distance.max() < 1e-6 * 1000 * shape.scale  # under a micrometre per metre of size


@pytest.mark.parametrize("class_id", range(6))
def test_parameters_vary_and_are_metric(class_id):
    params = [build_parts(class_id, s)[1] for s in range(30)]
    assert len(params[0]) >= 6
    varying = [k for k in params[0] if len({str(p[k]) for p in params}) > 1]
    assert len(varying) >= 6
    extents = [combine(build_parts(class_id, s)[0])[0].extents.max() for s in range(5)]
    assert all(0.04 < e < 0.4 for e in extents)  # household objects, in metres


def test_seed_fixes_the_shape():
    a, b = sample_shape(4, 11), sample_shape(4, 11)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.labels, b.labels)
    assert not np.array_equal(a.points, sample_shape(4, 12).points)


def test_folded_temples_rest_behind_the_front_without_touching_it():
    from scipy.spatial import cKDTree

    eyeglasses = next(c.id for c in CLASSES if c.name == "eyeglasses")
    folded = [s for s in range(40) if build_parts(eyeglasses, s)[1]["fold_deg"] == 90.0][:3]
    assert folded, "no fully folded eyeglasses in the first 40 seeds"
    for seed in folded:
        parts, params = build_parts(eyeglasses, seed)
        front = trimesh.util.concatenate([p.mesh for p in parts if not p.graspable])
        temples = trimesh.util.concatenate([p.mesh for p in parts if p.graspable])
        front_points = trimesh.sample.sample_surface(front, 40_000, seed=0)[0]
        # the temples' far ends: the part near the hinge meets the end piece by design
        far = temples.vertices[np.abs(temples.vertices[:, 0]) < 0.5 * params["bridge_width"] + params["lens_width"]]
        gap = cKDTree(front_points).query(far)[0].min()
        assert gap > 0.001, (seed, gap)  # metres: a folded temple must not pass through rim or lens
