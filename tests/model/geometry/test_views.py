import numpy as np
import pytest
from scipy.spatial.distance import pdist

from model.geometry.views import MAX_VIEWS, VIEWS, apply_views, served_views


def test_every_view_keeps_distances_so_one_neighbourhood_serves_all():
    pts = np.random.default_rng(0).normal(size=(50, 3))
    for name, view in VIEWS.items():
        assert np.allclose(pdist(pts @ view.T), pdist(pts)), name


def test_served_views_start_with_the_identity_and_are_bounded():
    assert np.array_equal(served_views(1)[0], np.eye(3))
    assert len(served_views(MAX_VIEWS)) == MAX_VIEWS
    for bad in (0, MAX_VIEWS + 1):
        with pytest.raises(ValueError, match="views must be"):
            served_views(bad)


def test_apply_views_stacks_one_copy_per_view():
    pts = np.random.default_rng(1).normal(size=(2, 10, 3)).astype(np.float32)
    out = apply_views(pts, served_views(2))
    assert out.shape == (2, 2, 10, 3) and out.dtype == np.float32
    np.testing.assert_allclose(out[0], pts, atol=1e-6)
    np.testing.assert_allclose(out[1][..., 1], -pts[..., 1], atol=1e-6)
