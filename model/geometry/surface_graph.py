"""Compiled kernels of the surface neighbourhood: a tangent-plane Delaunay graph and its rings.

Why compiled: both steps are short loops over each point's few neighbours, which numpy can only
express through large temporary arrays (sparse products, whole-graph sorts). Written as loops
and compiled with numba they run in a few milliseconds for 2,048 points, where qhull's 3-D
Delaunay alone took several times that (``bench/neighbourhoods.py`` measures both).

The graph (``tangent_delaunay``) joins each point to its *natural neighbours on the surface*:
its k-d tree neighbours are projected onto the point's tangent plane (normal from the nearest
points' covariance), and the ones whose bisectors bound the point's 2-D Voronoi cell there are
kept. A neighbour is a Voronoi neighbour of the origin exactly when its inverted image
``p / |p|^2`` is a vertex of the convex hull of the inverted images and the origin, so the test
is one small convex hull per point. Candidates that leave the tangent plane too steeply (the
other wall of a mug handle across the air gap, the far side of a thin blade) or that are longer
than ``alpha`` times the local spacing are never candidates. An edge found from either end is
kept, so the graph is symmetric.

``ring_order`` ranks every point's neighbours along any such graph by ring (hop count), then by
distance (a test holds it to that definition, computed with scipy).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from model.compiled import disk_cache

_CACHE = disk_cache(__file__)


@njit(cache=_CACHE, nogil=True)
def _cross(o0: float, o1: float, a0: float, a1: float, b0: float, b1: float) -> float:
    return (a0 - o0) * (b1 - o1) - (a1 - o1) * (b0 - o0)


@njit(cache=_CACHE, nogil=True)
def _hull_members(xs: np.ndarray, ys: np.ndarray, m: int, on_hull: np.ndarray, order: np.ndarray, chain: np.ndarray) -> None:
    """Mark the vertices of the 2-D convex hull of the first ``m`` points (Andrew's monotone
    chain; points on a hull edge but not at a corner are not vertices). ``order`` (m) and
    ``chain`` (2m + 1) are scratch space."""
    for t in range(m):  # insertion sort by (x, y): m is a few dozen at most
        p = t
        while p > 0 and (xs[order[p - 1]] > xs[t] or (xs[order[p - 1]] == xs[t] and ys[order[p - 1]] > ys[t])):
            order[p] = order[p - 1]
            p -= 1
        order[p] = t
    size = 0
    for t in range(m):  # lower hull
        p = order[t]
        while size >= 2 and _cross(xs[chain[size - 2]], ys[chain[size - 2]], xs[chain[size - 1]], ys[chain[size - 1]], xs[p], ys[p]) <= 0.0:
            size -= 1
        chain[size] = p
        size += 1
    lower = size + 1
    for t in range(m - 2, -1, -1):  # upper hull
        p = order[t]
        while (
            size >= lower
            and _cross(xs[chain[size - 2]], ys[chain[size - 2]], xs[chain[size - 1]], ys[chain[size - 1]], xs[p], ys[p]) <= 0.0
        ):
            size -= 1
        chain[size] = p
        size += 1
    for t in range(size):
        on_hull[chain[t]] = True


@njit(cache=_CACHE, nogil=True)
def tangent_delaunay(
    points: np.ndarray,
    candidates: np.ndarray,
    distances: np.ndarray,
    normals: np.ndarray,
    spacing: np.ndarray,
    alpha: float,
    max_slope: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Symmetric CSR adjacency ``(indptr, indices)`` of the tangent-plane Delaunay graph.

    ``candidates`` / ``distances``: (N, K) k-d tree neighbours of each point and their distances
    (the point itself may be among them); ``normals`` (N, 3) unit normals; ``spacing`` (N,) the
    local point spacing; an edge longer than ``alpha`` x the larger spacing of its ends, or
    rising above the tangent plane by more than ``max_slope`` (rise over run), is no candidate.
    Coincident points (repeats of a small upload) are joined to each other.
    """
    n, kk = candidates.shape
    out_deg = np.zeros(n, dtype=np.int64)
    out = np.empty((n, kk), dtype=np.int64)
    xs = np.empty(kk + 1)
    ys = np.empty(kk + 1)
    ids = np.empty(kk + 1, dtype=np.int64)
    on_hull = np.zeros(kk + 1, dtype=np.bool_)
    order = np.empty(kk + 1, dtype=np.int64)
    chain = np.empty(2 * kk + 3, dtype=np.int64)
    slope2 = max_slope * max_slope
    for i in range(n):
        nx, ny, nz = normals[i, 0], normals[i, 1], normals[i, 2]
        # a tangent basis (u, w) orthogonal to the normal
        if abs(nx) < 0.9:
            ux, uy, uz = 0.0, -nz, ny
        else:
            ux, uy, uz = nz, 0.0, -nx
        un = np.sqrt(ux * ux + uy * uy + uz * uz)
        ux, uy, uz = ux / un, uy / un, uz / un
        wx, wy, wz = ny * uz - nz * uy, nz * ux - nx * uz, nx * uy - ny * ux
        xs[0], ys[0], ids[0] = 0.0, 0.0, -1
        m = 1
        for t in range(kk):
            j = candidates[i, t]
            if j == i:
                continue
            length = distances[i, t]
            if length > alpha * max(spacing[i], spacing[j]):
                continue
            vx, vy, vz = points[j, 0] - points[i, 0], points[j, 1] - points[i, 1], points[j, 2] - points[i, 2]
            if length == 0.0:
                out[i, out_deg[i]] = j
                out_deg[i] += 1
                continue
            h = vx * nx + vy * ny + vz * nz
            a = vx * ux + vy * uy + vz * uz
            b = vx * wx + vy * wy + vz * wz
            r2 = a * a + b * b
            if h * h > slope2 * r2 or r2 == 0.0:
                continue
            xs[m], ys[m], ids[m] = a / r2, b / r2, j
            m += 1
        if m < 2:
            continue
        on_hull[:m] = False
        if m == 2:
            on_hull[1] = True
        else:
            _hull_members(xs, ys, m, on_hull, order, chain)
        for t in range(1, m):
            if on_hull[t]:
                out[i, out_deg[i]] = ids[t]
                out_deg[i] += 1
    # union of both directions, without repeats
    in_deg = np.zeros(n, dtype=np.int64)
    for i in range(n):
        for t in range(out_deg[i]):
            in_deg[out[i, t]] += 1
    in_ptr = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        in_ptr[i + 1] = in_ptr[i] + in_deg[i]
    fill = in_ptr[:-1].copy()
    incoming = np.empty(in_ptr[n], dtype=np.int64)
    for i in range(n):
        for t in range(out_deg[i]):
            j = out[i, t]
            incoming[fill[j]] = i
            fill[j] += 1
    seen = np.full(n, -1, dtype=np.int64)
    indptr = np.zeros(n + 1, dtype=np.int64)
    indices = np.empty(in_ptr[n] + out_deg.sum(), dtype=np.int64)
    size = 0
    for i in range(n):
        seen[i] = i
        for t in range(out_deg[i]):
            j = out[i, t]
            if seen[j] != i:
                seen[j] = i
                indices[size] = j
                size += 1
        for t in range(in_ptr[i], in_ptr[i + 1]):
            j = incoming[t]
            if seen[j] != i:
                seen[j] = i
                indices[size] = j
                size += 1
        indptr[i + 1] = size
    return indptr, indices[:size]


@njit(cache=_CACHE, nogil=True)
def ring_order(points: np.ndarray, indptr: np.ndarray, indices: np.ndarray, k: int, max_rings: int) -> np.ndarray:
    """(N, k) neighbours of each point along the graph: by ring (hop count), then distance, then
    index; the point itself first. Rings 1 and 2 when they hold k points, else up to
    ``max_rings``; a point that still has fewer (an isolated cluster) is padded with itself."""
    n = len(points)
    out = np.empty((n, k), dtype=np.int64)
    ring = np.full(n, -1, dtype=np.int64)
    cand = np.empty(n, dtype=np.int64)
    top_key = np.empty(k)
    top_idx = np.empty(k, dtype=np.int64)
    for i in range(n):
        # breadth-first from i, two rings first
        size = 0
        ring[i] = 0
        cand[size] = i
        size += 1
        start, depth, limit = 0, 0, 2
        while True:
            end = size
            while depth < limit and start < end:
                for s in range(start, end):
                    c = cand[s]
                    for t in range(indptr[c], indptr[c + 1]):
                        j = indices[t]
                        if ring[j] < 0:
                            ring[j] = depth + 1
                            cand[size] = j
                            size += 1
                depth += 1
                start, end = end, size
            if size >= k or limit >= max_rings:
                break
            limit = max_rings
        # the k smallest (key, index), kept sorted by insertion; the key of two rings carries the
        # row term i * 64 of the vectorised sort this replaces, so rounding ties fall the same way
        row = i * 64.0 if limit == 2 else 0.0
        filled = 0
        for s in range(size):
            j = cand[s]
            dx, dy, dz = points[j, 0] - points[i, 0], points[j, 1] - points[i, 1], points[j, 2] - points[i, 2]
            key = row + ring[j] * 4.0 + np.sqrt(dx * dx + dy * dy + dz * dz)
            if filled == k and (key > top_key[k - 1] or (key == top_key[k - 1] and j > top_idx[k - 1])):
                continue
            if filled < k:
                pos = filled
                filled += 1
            else:
                pos = k - 1
            while pos > 0 and (top_key[pos - 1] > key or (top_key[pos - 1] == key and top_idx[pos - 1] > j)):
                top_key[pos] = top_key[pos - 1]
                top_idx[pos] = top_idx[pos - 1]
                pos -= 1
            top_key[pos] = key
            top_idx[pos] = j
        for s in range(k):
            out[i, s] = top_idx[s] if s < filled else i
        for s in range(size):
            ring[cand[s]] = -1
    return out


@njit(cache=_CACHE, nogil=True)
def plane_normals(points: np.ndarray, near: np.ndarray) -> np.ndarray:
    """(N, 3) unit normals: the least-variance direction of each point's ``near`` (N, m) points,
    from the closed-form eigenvalues of the 3 x 3 covariance and a cross product of the rows of
    (C - lambda I); (0, 0, 1) where the points give no direction (all coincide)."""
    n, m = near.shape
    normals = np.empty((n, 3))
    for i in range(n):
        mx = my = mz = 0.0
        for t in range(m):
            j = near[i, t]
            mx += points[j, 0]
            my += points[j, 1]
            mz += points[j, 2]
        mx, my, mz = mx / m, my / m, mz / m
        a00 = a01 = a02 = a11 = a12 = a22 = 0.0
        for t in range(m):
            j = near[i, t]
            x, y, z = points[j, 0] - mx, points[j, 1] - my, points[j, 2] - mz
            a00 += x * x
            a01 += x * y
            a02 += x * z
            a11 += y * y
            a12 += y * z
            a22 += z * z
        q = (a00 + a11 + a22) / 3.0
        p1 = a01 * a01 + a02 * a02 + a12 * a12
        p2 = (a00 - q) ** 2 + (a11 - q) ** 2 + (a22 - q) ** 2 + 2.0 * p1
        normals[i, 0], normals[i, 1], normals[i, 2] = 0.0, 0.0, 1.0
        if p2 <= 0.0:
            continue
        p = np.sqrt(p2 / 6.0)
        b00, b11, b22 = (a00 - q) / p, (a11 - q) / p, (a22 - q) / p
        b01, b02, b12 = a01 / p, a02 / p, a12 / p
        r = 0.5 * (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) + b02 * (b01 * b12 - b11 * b02))
        r = min(1.0, max(-1.0, r))
        smallest = q + 2.0 * p * np.cos(np.arccos(r) / 3.0 + 2.0 * np.pi / 3.0)
        r0 = (a00 - smallest, a01, a02)
        r1 = (a01, a11 - smallest, a12)
        r2 = (a02, a12, a22 - smallest)
        best = 0.0
        for u, v in ((r0, r1), (r0, r2), (r1, r2)):
            cx, cy, cz = u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]
            norm = cx * cx + cy * cy + cz * cz
            if norm > best:
                best = norm
                normals[i, 0], normals[i, 1], normals[i, 2] = cx, cy, cz
        if best > 0.0:
            scale = 1.0 / np.sqrt(best)
            normals[i, 0] *= scale
            normals[i, 1] *= scale
            normals[i, 2] *= scale
    return normals
