"""Neighbour indices for the spatial-transform block: Euclidean k-NN or rings along a surface graph.

The paper's enhancement takes neighbours along a surface mesh reconstructed from the points,
so that a mug handle's points do not borrow neighbours from the body across the air gap. Two
surface graphs are built here, both pruned by an alpha rule relative to the local point
spacing: ``tangent`` joins each point to its natural neighbours in its own tangent plane
(``tangent_graph``, compiled kernels in ``model.geometry.surface_graph``), ``delaunay`` keeps the
edges of a 3-D Delaunay tetrahedralisation (qhull, via scipy) that the 1.0.0-1.2.0 weights were
trained on. The card names the one served. Why these and not ball pivoting or Point2Mesh, and
what each costs and scores, is measured in ``docs/neighbourhoods.md``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
import scipy.sparse as sp
from scipy.spatial import Delaunay, QhullError, cKDTree

from model.geometry.surface_graph import plane_normals, ring_order, tangent_delaunay

Method = Literal["knn", "mesh"]
Graph = Literal["delaunay", "tangent"]  # how "mesh" builds its surface graph
METHODS: tuple[str, ...] = get_args(Method)
GRAPHS: tuple[str, ...] = get_args(Graph)
SPACING_NEIGHBOURS = 8
MAX_RINGS = 4
TANGENT_CANDIDATES = 16
NORMAL_NEIGHBOURS = 10
TANGENT_MAX_SLOPE = 1.0  # rise over run: 45 degrees out of the tangent plane


@dataclass
class Neighbourhood:
    """(N, k) int64 indices and how they were obtained, so callers can report a fallback."""

    indices: np.ndarray
    method: str
    fallback_reason: str | None = None


def knn_indices(points: np.ndarray, k: int) -> np.ndarray:
    """k nearest points by Euclidean distance, the point itself first (as DGCNN's knn does)."""
    k_eff = min(k, len(points))
    _, idx = cKDTree(points).query(points, k=k_eff)
    idx = np.asarray(idx, dtype=np.int64).reshape(len(points), k_eff)
    return _pad(idx, k)


def _pad(idx: np.ndarray, k: int) -> np.ndarray:
    if idx.shape[1] >= k:
        return idx[:, :k]
    pad = np.repeat(idx[:, :1], k - idx.shape[1], axis=1)
    return np.concatenate([idx, pad], axis=1)


BITMAP_MAX_POINTS = 4096


def unique_edges(simplices: np.ndarray, n: int) -> np.ndarray:
    """Sorted unique keys ``i * n + j`` (i < j) of the tetrahedra's edges.

    Each edge is shared by several tetrahedra. Marking keys in an n x n bitmap and reading it
    back gives the same sorted keys as ``np.unique`` without its sort, several times faster at
    2,048 points; above ``BITMAP_MAX_POINTS`` the bitmap would outgrow 16 MB and ``np.unique``
    is used.
    """
    first, second = simplices[:, [0, 0, 0, 1, 1, 2]].ravel(), simplices[:, [1, 2, 3, 2, 3, 3]].ravel()
    keys = np.minimum(first, second).astype(np.int64) * n + np.maximum(first, second)
    if n > BITMAP_MAX_POINTS:
        return np.unique(keys)
    seen = np.zeros(n * n, dtype=bool)
    seen[keys] = True
    return np.flatnonzero(seen)


def delaunay_alpha_graph(points: np.ndarray, alpha: float = 2.0) -> sp.csr_matrix:
    """Symmetric adjacency of Delaunay edges no longer than ``alpha`` x the local spacing.

    The local spacing of an edge is the larger of its two endpoints' mean distance to their
    nearest ``SPACING_NEIGHBOURS`` points, so the rule adapts to uneven density instead of
    using one global radius. ``QJ`` (joggle) lets qhull triangulate flat or duplicated input.
    """
    n = len(points)
    tri = Delaunay(points, qhull_options="QJ Qbb Qc")
    keys = unique_edges(tri.simplices, n)
    i, j = keys // n, keys % n
    dists, _ = cKDTree(points).query(points, k=min(SPACING_NEIGHBOURS + 1, n))
    spacing = dists[:, 1:].mean(axis=1)
    length = np.linalg.norm(points[i] - points[j], axis=1)
    keep = length <= alpha * np.maximum(spacing[i], spacing[j])
    i, j = i[keep], j[keep]
    data = np.ones(2 * len(i), dtype=np.int8)
    return sp.csr_matrix((data, (np.concatenate([i, j]), np.concatenate([j, i]))), shape=(n, n))


def ring_neighbours(points: np.ndarray, graph: sp.csr_matrix, k: int) -> np.ndarray:
    """For each point its k nearest points along the graph: by ring (hop count), then distance.

    The point itself is ring 0. Rings 1 and 2 when they hold k points; the few points whose
    first two rings hold fewer (thin parts, sparse regions) search on up to ``MAX_RINGS``. A
    point that still has fewer (an isolated cluster) is padded with its own index, which adds
    nothing under the max over neighbours. Compiled (``model.geometry.surface_graph``).
    """
    graph = graph.tocsr()
    pts = np.ascontiguousarray(points, dtype=np.float64)
    return ring_order(pts, graph.indptr.astype(np.int64), graph.indices.astype(np.int64), k, MAX_RINGS)


def tangent_graph(points: np.ndarray, alpha: float = 2.0, max_slope: float = TANGENT_MAX_SLOPE) -> sp.csr_matrix:
    """Symmetric adjacency of each point's natural neighbours in its tangent plane
    (``model.geometry.surface_graph.tangent_delaunay``), among its ``TANGENT_CANDIDATES``
    nearest points, with the alpha rule of ``delaunay_alpha_graph``.

    The normal of a point is the least-variance direction of its ``NORMAL_NEIGHBOURS`` nearest
    points; its sign does not matter, as the test uses the tangent plane only. Repeated points
    (a small upload resampled up to the network's size) would fill each other's candidate lists,
    so the graph is built over the distinct points; every copy then has its original's edges,
    and the copies of a point are joined to each other.
    """
    pts = np.ascontiguousarray(points, dtype=np.float64)
    graph = _tangent_graph(pts, alpha, max_slope)
    if graph is not None:
        return graph
    distinct, inverse = np.unique(pts, axis=0, return_inverse=True)
    graph = _tangent_graph(distinct, alpha, max_slope, repeats=False)
    copies = sp.csr_matrix((np.ones(len(pts), dtype=np.int8), (np.arange(len(pts)), inverse.reshape(-1))), shape=(len(pts), len(distinct)))
    full = (copies @ graph @ copies.T + copies @ copies.T).tocsr()
    full.setdiag(0)
    full.eliminate_zeros()
    full.data[:] = 1
    return full


def _tangent_graph(points: np.ndarray, alpha: float, max_slope: float, repeats: bool = True) -> sp.csr_matrix | None:
    """The graph of distinct points; None when ``repeats`` and some point is repeated."""
    n = len(points)
    dists, idx = cKDTree(points).query(points, k=min(TANGENT_CANDIDATES + 1, n), workers=-1)
    if repeats and n > 1 and dists[:, 1].min() == 0.0:
        return None
    spacing = dists[:, 1 : SPACING_NEIGHBOURS + 1].mean(axis=1)
    idx = idx.astype(np.int64)
    normals = plane_normals(points, np.ascontiguousarray(idx[:, :NORMAL_NEIGHBOURS]))
    indptr, indices = tangent_delaunay(points, idx, dists, normals, spacing, float(alpha), float(max_slope))
    return sp.csr_matrix((np.ones(len(indices), dtype=np.int8), indices, indptr), shape=(n, n))


def neighbourhood(points: np.ndarray, k: int = 20, method: str = "mesh", alpha: float = 2.0, graph: str = "delaunay") -> Neighbourhood:
    """Neighbour indices by ``method``; the mesh path falls back to k-NN, saying why.

    Degenerate input (all points identical, collinear, too few) cannot be meshed; rather than
    fail a request, the caller gets Euclidean neighbours and a reason it can log or return.
    """
    pts = np.asarray(points, dtype=np.float64)
    if method == "knn":
        return Neighbourhood(knn_indices(pts, k), "knn")
    if method != "mesh":
        raise ValueError(f"unknown neighbourhood method {method!r}; use one of {METHODS}")
    if graph not in GRAPHS:
        raise ValueError(f"unknown surface graph {graph!r}; use one of {GRAPHS}")
    try:
        if len(pts) < 5:
            raise ValueError("fewer than 5 points")
        if np.ptp(pts, axis=0).max() <= 1e-9:
            raise ValueError("all points coincide")
        edges = delaunay_alpha_graph(pts, alpha) if graph == "delaunay" else tangent_graph(pts, alpha)
        return Neighbourhood(ring_neighbours(pts, edges, k), "mesh")
    except (QhullError, ValueError) as exc:
        return Neighbourhood(knn_indices(pts, k), "knn", fallback_reason=f"mesh reconstruction failed: {exc}")
