import numpy as np

from model.geometry.normalize import normalize_points
from model.geometry.resample import nearest_sampled, resample_indices


def test_resample_counts_and_determinism():
    for n in (100, 2048, 200_000):
        idx = resample_indices(n, 2048)
        assert len(idx) == 2048 and idx.max() < n
        assert np.array_equal(idx, resample_indices(n, 2048))
    assert set(resample_indices(100, 2048)) == set(range(100))  # every small-upload point is used
    assert len(set(resample_indices(5000, 2048))) == 2048  # no repeats when there is enough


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
