import numpy as np
import pytest
import scipy.sparse as sp

from model.data.generate import sample_shape
from model.geometry.neighbourhood import (
    delaunay_alpha_graph,
    hop_counts,
    knn_indices,
    neighbourhood,
    ring_neighbours,
    unique_edges,
)


def test_knn_self_first_and_padded(rng):
    pts = rng.normal(size=(50, 3))
    idx = knn_indices(pts, 20)
    assert idx.shape == (50, 20) and (idx[:, 0] == np.arange(50)).all()
    small = knn_indices(pts[:5], 20)
    assert small.shape == (5, 20)


def test_rings_order_by_hop_then_distance():
    # a path graph 0-1-2-3-4 with point 4 placed right next to point 0
    pts = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0], [0.1, 0, 0]], dtype=float)
    edges = [(0, 1), (1, 2), (2, 3), (3, 4)]
    i, j = zip(*edges)
    graph = sp.csr_matrix((np.ones(8, np.int8), (list(i) + list(j), list(j) + list(i))), shape=(5, 5))
    idx = ring_neighbours(pts, graph, 5)
    # for point 0: itself, ring 1 = {1}, ring 2 = {2}, ring 3 = {3}, ring 4 = {4}: 4 is last although nearest
    assert idx[0].tolist() == [0, 1, 2, 3, 4]
    assert ring_neighbours(pts, graph, 7)[0].tolist()[-2:] == [0, 0]  # padded with itself


def test_mesh_neighbours_on_a_generated_shape():
    shape = sample_shape(4, 0)
    nb = neighbourhood(shape.points, 20, "mesh")
    assert nb.method == "mesh" and nb.fallback_reason is None
    assert nb.indices.shape == (2048, 20) and (nb.indices[:, 0] == np.arange(2048)).all()
    assert nb.indices.min() >= 0 and nb.indices.max() < 2048


def test_alpha_graph_drops_long_edges(rng):
    # two parallel sheets 0.5 apart, points 0.05 apart in each: no edge should join them
    g = np.stack(np.meshgrid(np.arange(20) * 0.05, np.arange(20) * 0.05), -1).reshape(-1, 2)
    pts = np.vstack([np.c_[g, np.zeros(len(g))], np.c_[g, np.full(len(g), 0.5)]]) + rng.normal(0, 1e-3, (800, 3))
    graph = delaunay_alpha_graph(pts).tocoo()
    crossing = (pts[graph.row, 2] > 0.25) != (pts[graph.col, 2] > 0.25)
    assert graph.nnz > 0 and not crossing.any()


@pytest.mark.parametrize(
    "points",
    [
        np.zeros((100, 3)),
        np.c_[np.linspace(0, 1, 100), np.zeros(100), np.zeros(100)],
        np.c_[np.random.default_rng(0).random((100, 2)), np.zeros(100)],
        np.repeat(np.random.default_rng(1).random((10, 3)), 10, axis=0),
        np.random.default_rng(2).random((3, 3)),
    ],
    ids=["identical", "collinear", "planar", "duplicates", "three-points"],
)
def test_degenerate_input_never_fails(points):
    nb = neighbourhood(points, 20, "mesh")
    assert nb.indices.shape == (len(points), 20)
    assert nb.indices.min() >= 0 and nb.indices.max() < len(points)
    if nb.method == "knn":
        assert nb.fallback_reason


def test_unknown_method():
    with pytest.raises(ValueError):
        neighbourhood(np.zeros((10, 3)), 4, "voronoi")


def test_hop_counts_match_scipy_shortest_path(rng):
    from scipy.sparse.csgraph import shortest_path

    pts = rng.normal(size=(300, 3))
    graph = delaunay_alpha_graph(pts, alpha=1.2)  # tight alpha: several components and long chains
    step = (graph.astype(np.int32) + sp.identity(300, dtype=np.int32, format="csr")).tocsr()
    sources = np.array([0, 7, 99, 299])
    expected = shortest_path(graph, unweighted=True, directed=False, indices=sources)
    expected[expected > 3] = np.inf
    assert np.array_equal(hop_counts(step, sources, 3), expected)
    assert np.isinf(expected).any() and (expected == 3).any()


@pytest.mark.parametrize("n", [50, 5000])  # the bitmap, and the np.unique path above BITMAP_MAX_POINTS
def test_unique_edges_are_each_edge_once_sorted(rng, n):
    simplices = np.stack([rng.choice(n, 4, replace=False) for _ in range(300)])
    expected = sorted({min(a, b) * n + max(a, b) for t in simplices.tolist() for i, a in enumerate(t) for b in t[i + 1 :]})
    assert unique_edges(simplices, n).tolist() == expected
