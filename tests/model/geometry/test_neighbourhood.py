import numpy as np
import pytest
import scipy.sparse as sp

from model.data.generate import sample_shape
from model.geometry.neighbourhood import (
    MAX_RINGS,
    delaunay_alpha_graph,
    knn_indices,
    neighbourhood,
    ring_neighbours,
    tangent_graph,
    unique_edges,
)
from model.geometry.surface_graph import plane_normals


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
@pytest.mark.parametrize("graph", ["delaunay", "tangent"])
def test_degenerate_input_never_fails(points, graph):
    nb = neighbourhood(points, 20, "mesh", graph=graph)
    assert nb.indices.shape == (len(points), 20)
    assert nb.indices.min() >= 0 and nb.indices.max() < len(points)
    if nb.method == "knn":
        assert nb.fallback_reason


def test_unknown_method_or_graph():
    with pytest.raises(ValueError):
        neighbourhood(np.zeros((10, 3)), 4, "voronoi")
    with pytest.raises(ValueError):
        neighbourhood(np.zeros((10, 3)), 4, "mesh", graph="voronoi")


def reference_rings(points: np.ndarray, graph: sp.csr_matrix, k: int) -> np.ndarray:
    """The ring order by its definition: hop counts from scipy, then (hops, distance, index)."""
    from scipy.sparse.csgraph import shortest_path

    hops = shortest_path(graph, unweighted=True, directed=False)
    out = np.repeat(np.arange(len(points))[:, None], k, axis=1)
    for i in range(len(points)):
        reach = 2 if (hops[i] <= 2).sum() >= k else MAX_RINGS
        cand = np.flatnonzero(hops[i] <= reach)
        dist = np.linalg.norm(points[cand] - points[i], axis=1)
        chosen = cand[np.lexsort((cand, dist, hops[i, cand]))][:k]
        out[i, : len(chosen)] = chosen
    return out


@pytest.mark.parametrize("alpha", [1.2, 2.0])  # tight: several components and long chains
def test_ring_order_matches_its_definition(rng, alpha):
    pts = rng.normal(size=(300, 3))
    graph = delaunay_alpha_graph(pts, alpha=alpha)
    assert np.array_equal(ring_neighbours(pts, graph, 20), reference_rings(pts, graph, 20))


def test_tangent_graph_on_a_lattice_joins_exactly_the_lattice_neighbours(rng):
    # a slightly jittered triangular lattice in a tilted plane: inside, the natural neighbours of
    # a point are its six lattice neighbours
    a, b = np.meshgrid(np.arange(20), np.arange(20))
    flat = np.c_[(a + 0.5 * (b % 2)).ravel(), (b * np.sqrt(3) / 2).ravel()] * 0.05
    flat += rng.normal(0, 1e-4, flat.shape)
    tilt = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(0.7), np.sin(0.7)]])
    pts = flat @ tilt
    graph = tangent_graph(pts).tocoo()
    lengths = np.linalg.norm(pts[graph.row] - pts[graph.col], axis=1)
    inner = np.flatnonzero((a.ravel() > 1) & (a.ravel() < 18) & (b.ravel() > 1) & (b.ravel() < 18))
    degree = np.bincount(graph.row, minlength=len(pts))
    assert (degree[inner] == 6).all()
    assert lengths[np.isin(graph.row, inner)].max() < 0.06  # lattice spacing 0.05: no edge skips a point
    assert (graph != graph.T).nnz == 0


def test_tangent_graph_does_not_cross_between_sheets(rng):
    # two sheets 0.08 apart, points 0.05 apart in each: within the alpha rule's reach (2 x the
    # spacing), so only the tangent-plane test can keep them apart; the 3-D Delaunay does not
    g = np.stack(np.meshgrid(np.arange(20) * 0.05, np.arange(20) * 0.05), -1).reshape(-1, 2)
    pts = np.vstack([np.c_[g, np.zeros(len(g))], np.c_[g, np.full(len(g), 0.08)]]) + rng.normal(0, 1e-3, (800, 3))
    inner = ((pts[:, :2] > 0.1) & (pts[:, :2] < 0.85)).all(axis=1)  # the sheets' borders have unbounded cells

    def crossings(graph: sp.csr_matrix) -> int:
        g = graph.tocoo()
        return int((((pts[g.row, 2] > 0.04) != (pts[g.col, 2] > 0.04)) & inner[g.row]).sum())

    assert tangent_graph(pts).nnz > 0 and crossings(tangent_graph(pts)) == 0
    assert crossings(delaunay_alpha_graph(pts)) > 1000


def test_tangent_graph_joins_repeated_points_and_keeps_their_edges(rng):
    pts = rng.normal(size=(200, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    repeated = np.vstack([pts, pts[:50]])
    single, double = tangent_graph(pts), tangent_graph(repeated).tocsr()
    assert double[3, 203] == 1  # a copy is joined to its original
    originals = {int(j) % 200 for j in double[203].indices}  # a copy's neighbours, as originals
    assert originals - {3} == set(single[3].indices.tolist())  # it has its original's edges


def test_plane_normals_match_the_covariance_eigenvector(rng):
    pts = rng.normal(size=(300, 3)) * [1.0, 0.7, 0.05]
    near = np.argsort(np.linalg.norm(pts[:, None] - pts[None], axis=2), axis=1)[:, :10]
    normals = plane_normals(pts, near)
    centred = pts[near] - pts[near].mean(axis=1, keepdims=True)
    expected = np.linalg.eigh(centred.transpose(0, 2, 1) @ centred)[1][:, :, 0]
    assert np.allclose(np.abs((normals * expected).sum(axis=1)), 1.0, atol=1e-6)


@pytest.mark.parametrize("graph", ["delaunay", "tangent"])
def test_both_graphs_on_a_generated_shape(graph):
    shape = sample_shape(4, 0)
    nb = neighbourhood(shape.points, 20, "mesh", graph=graph)
    assert nb.method == "mesh" and nb.fallback_reason is None and nb.indices.shape == (2048, 20)
    assert (nb.indices[:, 0] == np.arange(2048)).all()


@pytest.mark.parametrize("n", [50, 5000])  # the bitmap, and the np.unique path above BITMAP_MAX_POINTS
def test_unique_edges_are_each_edge_once_sorted(rng, n):
    simplices = np.stack([rng.choice(n, 4, replace=False) for _ in range(300)])
    expected = sorted({min(a, b) * n + max(a, b) for t in simplices.tolist() for i, a in enumerate(t) for b in t[i + 1 :]})
    assert unique_edges(simplices, n).tolist() == expected
