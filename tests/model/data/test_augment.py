import numpy as np
import pytest

from model.data import augment
from model.data.generate import sample_shape


def test_rotations_are_proper(rng):
    for mode in ("up", "so3"):
        r = augment.random_rotation(rng, mode)
        assert np.allclose(r @ r.T, np.eye(3), atol=1e-9) and np.isclose(np.linalg.det(r), 1.0)
    up = augment.random_rotation(rng, "up")
    assert np.allclose(up[2], [0, 0, 1])


def test_jitter_is_small_and_clipped(rng):
    pts = np.zeros((1000, 3), dtype=np.float32)
    out = augment.jitter(pts, rng, sigma=0.01, clip=0.02)
    assert 0.007 < out.std() < 0.013 and np.abs(out).max() <= 0.02


def test_density_field_leaves_regions_under_a_fifth(rng):
    pts = sample_shape(4, 0).points
    w = augment.density_weights(pts, rng)
    assert w.min() / w.max() < 0.2
    keep = augment.thin_by_density(pts, 500, rng)
    assert len(np.unique(keep)) == 500


def test_hidden_point_removal_sees_one_side():
    theta = np.linspace(0, np.pi, 40)
    phi = np.linspace(0, 2 * np.pi, 80)
    t, p = np.meshgrid(theta, phi)
    sphere = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1).reshape(-1, 3)
    visible = augment.visible_from(sphere, np.array([0.0, 0.0, 5.0]))
    assert 0.2 * len(sphere) < len(visible) < 0.7 * len(sphere)
    assert sphere[visible, 2].min() > -0.3


def test_mirror_keeps_distances_and_flips_about_half(rng):
    from scipy.spatial.distance import pdist

    pts = sample_shape(0, 0).points[:200]
    flipped = 0
    for _ in range(200):
        out = augment.mirror(pts, rng)
        assert np.allclose(pdist(out), pdist(pts), atol=1e-5)
        flipped += bool(np.allclose(out[:, 1], -pts[:, 1]) and not np.allclose(pts[:, 1], 0))
    assert 70 < flipped < 130


def test_augment_draws_nothing_for_mirror_unless_asked():
    pts = sample_shape(0, 0).points[:100]
    config = {"rotation": "up", "jitter": 0.01}
    a = augment.augment(pts, np.random.default_rng(3), config)
    b = augment.augment(pts, np.random.default_rng(3), {**config, "mirror": False})
    assert np.array_equal(a, b)


def test_jitter_range_draws_a_sigma_per_visit(rng):
    sigmas = [augment.jitter_sigma([0.0, 0.01], rng) for _ in range(500)]
    assert 0.0 <= min(sigmas) < 0.001 and 0.009 < max(sigmas) <= 0.01
    assert augment.jitter_sigma(0.01, rng) == 0.01
    pts = np.zeros((2000, 3), dtype=np.float32)
    spreads = [augment.augment(pts, rng, {"scale_translate": False, "jitter": [0.0, 0.01]}).std() for _ in range(50)]
    assert min(spreads) < 0.003 and max(spreads) > 0.007


def test_jitter_range_refuses_a_backwards_range(rng):
    with pytest.raises(ValueError, match="low <= high"):
        augment.jitter_sigma([0.01, 0.0], rng)


def test_frame_yaw_turns_about_up_within_the_range(rng):
    from scipy.spatial.distance import pdist

    pts = sample_shape(3, 0).points[:200].astype(np.float32)
    angles = []
    for _ in range(300):
        out = augment.frame_yaw(pts, rng, 20.0)
        assert np.allclose(pdist(out), pdist(pts), atol=1e-5)
        assert np.allclose(out[:, 2], pts[:, 2], atol=1e-6)
        # the angle that takes the first point's horizontal position to its new one
        a, b = pts[0, :2], out[0, :2]
        angles.append(np.degrees(np.arctan2(a[0] * b[1] - a[1] * b[0], a @ b)))
    assert -20.0 <= min(angles) < -17.0 and 17.0 < max(angles) <= 20.0


def test_frame_flip_reverses_the_long_axis_about_as_often_as_asked(rng):
    from scipy.spatial.distance import pdist

    pts = sample_shape(3, 0).points[:200].astype(np.float32)
    flipped = 0
    for _ in range(400):
        out = augment.frame_flip(pts, rng, 0.25)
        assert np.allclose(pdist(out), pdist(pts), atol=1e-5)
        assert np.array_equal(out[:, 1:], pts[:, 1:])
        flipped += bool(np.array_equal(out[:, 0], -pts[:, 0]))
    assert 70 < flipped < 130
    assert np.array_equal(augment.frame_flip(pts, rng, 0.0), pts)
