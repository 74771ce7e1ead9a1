"""Grasp regions: the graspable points split into the pieces a gripper can take hold of.

A planner needs where and how to grasp, not a label per point: a mug has one handle, scissors two
rings and eyeglasses two temples, and each is a separate target. The graspable points are split
into connected components of their k-nearest-neighbour graph, without edges longer than a few
times the typical one (so a component follows the surface and stops at an air gap). Pieces that
touch (scissor rings meet at the pivot, folded temples cross) form one component; while there
are fewer components than the class has pieces (``ObjectClass.grasp_regions``), the largest is
split in two by 2-means. Each region is summarised in the upload's own frame and units:

- ``grasp_point``: the region's own point nearest its centroid (a handle's or a ring's centroid
  lies in its hole, the grasp point on it);
- ``centroid`` and the principal axes (PCA, longest first) with the extent along each: the axis
  a parallel gripper closes across is usually the last one;
- ``approach``: the mean outward surface normal of the region, from local PCA normals turned to
  point away from the whole object's centroid (the direction a gripper comes in from);
- ``mean_probability``: how sure the network is of the region.

Components smaller than ``MIN_REGION_SHARE`` of the graspable points (and than ``MIN_REGION_POINTS``)
are stray labels, not grasp targets, and are left out. Large clouds are summarised from a
deterministic subsample of ``MAX_POINTS`` points and every graspable point takes its nearest
subsampled point's region.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from model.geometry.resample import resample_indices

MAX_POINTS = 20_000
LINK_NEIGHBOURS = 10
LINK_SPACINGS = 6.0  # an edge is cut when longer than this many median nearest-neighbour distances
NORMAL_NEIGHBOURS = 12
MIN_REGION_POINTS = 5
MIN_REGION_SHARE = 0.1


@dataclass(frozen=True)
class GraspRegion:
    """One graspable piece, in the upload's frame and units."""

    point_count: int
    grasp_point: tuple[float, float, float]  # the region's point nearest its centroid
    centroid: tuple[float, float, float]
    axes: tuple[tuple[float, float, float], ...]  # unit principal axes, longest extent first
    extents: tuple[float, float, float]  # max - min along each axis
    approach: tuple[float, float, float]  # unit mean outward normal
    mean_probability: float


def _components(points: np.ndarray) -> np.ndarray:
    """Component index per point of the k-NN graph without its overlong edges."""
    k = min(LINK_NEIGHBOURS, len(points) - 1)
    dist, idx = cKDTree(points).query(points, k=k + 1)
    keep = dist[:, 1:] < LINK_SPACINGS * float(np.median(dist[:, 1]))
    rows = np.repeat(np.arange(len(points)), k)[keep.ravel()]
    cols = idx[:, 1:].ravel()[keep.ravel()]
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(points), len(points)))
    return connected_components(graph, directed=False)[1]


def _split_in_two(points: np.ndarray) -> np.ndarray:
    """0/1 per point: 2-means from the two points farthest apart (deterministic)."""
    a = int(np.argmax(np.linalg.norm(points - points.mean(axis=0), axis=1)))
    b = int(np.argmax(np.linalg.norm(points - points[a], axis=1)))
    centres = points[[a, b]].astype(np.float64)
    side = np.zeros(len(points), dtype=np.int64)
    for _ in range(20):
        side = np.argmin(((points[:, None, :] - centres[None]) ** 2).sum(axis=2), axis=1)
        if side.min() == side.max():
            break
        moved = np.stack([points[side == s].mean(axis=0) for s in (0, 1)])
        if np.allclose(moved, centres):
            break
        centres = moved
    return side


def _outward_normals(points: np.ndarray, tree: cKDTree, at: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Local PCA normals at ``at`` (indices), each turned away from the object's centre."""
    k = min(NORMAL_NEIGHBOURS, len(points))
    _, idx = tree.query(points[at], k=k)
    local = points[idx] - points[idx].mean(axis=1, keepdims=True)
    _, _, vt = np.linalg.svd(local, full_matrices=False)
    normals = vt[:, -1, :]
    flip = np.einsum("ij,ij->i", normals, points[at] - centre) < 0
    normals[flip] *= -1
    return normals


def _summary(points: np.ndarray, probability: np.ndarray, normals: np.ndarray) -> GraspRegion:
    centroid = points.mean(axis=0)
    centred = points - centroid
    _, _, vt = np.linalg.svd(centred, full_matrices=False) if len(points) > 1 else (None, None, np.eye(3))
    axes = vt[:3] if len(vt) == 3 else np.eye(3)
    projected = centred @ axes.T
    extents = projected.max(axis=0) - projected.min(axis=0)
    order = np.argsort(-extents)
    axes, extents = axes[order], extents[order]
    approach = normals.mean(axis=0)
    norm = float(np.linalg.norm(approach))
    approach = approach / norm if norm > 1e-12 else np.zeros(3)
    r = lambda v: tuple(round(float(x), 6) for x in v)  # noqa: E731
    nearest = points[int(np.argmin(np.linalg.norm(points - centroid, axis=1)))]
    return GraspRegion(
        point_count=len(points),
        grasp_point=r(nearest),
        centroid=r(centroid),
        axes=tuple(r(a) for a in axes),
        extents=r(extents),
        approach=r(approach),
        mean_probability=round(float(probability.mean()), 4),
    )


def grasp_regions(points: np.ndarray, labels: np.ndarray, probability: np.ndarray, pieces: int = 1) -> tuple[list[GraspRegion], np.ndarray]:
    """The regions, largest first, and each point's region index (-1: not in a region).
    ``pieces``: how many regions the class has (``ObjectClass.grasp_regions``)."""
    points = np.asarray(points, dtype=np.float64)
    region_of = np.full(len(points), -1, dtype=np.int64)
    graspable = np.flatnonzero(labels > 0)
    if len(graspable) < MIN_REGION_POINTS:
        return [], region_of
    sample = np.unique(resample_indices(len(points), MAX_POINTS)) if len(points) > MAX_POINTS else np.arange(len(points))
    cloud = points[sample]
    held = np.flatnonzero(labels[sample] > 0)  # graspable points of the sample
    component = _components(cloud[held])
    minimum = max(MIN_REGION_POINTS, MIN_REGION_SHARE * len(held))
    while True:
        counts = np.bincount(component)
        big = [c for c in np.argsort(-counts, kind="stable") if counts[c] >= minimum]
        if len(big) >= pieces or not big or counts[big[0]] < 2 * minimum:
            break
        members = np.flatnonzero(component == big[0])
        component[members[_split_in_two(cloud[held][members]) == 1]] = component.max() + 1
    if not big:
        return [], region_of
    rank = np.full(len(counts), -1)
    rank[big] = np.arange(len(big))
    sample_region = rank[component]
    # every graspable point of the upload takes the region of its nearest graspable sample point
    _, nearest = cKDTree(cloud[held]).query(points[graspable], k=1)
    region_of[graspable] = sample_region[nearest]
    tree, centre = cKDTree(cloud), cloud.mean(axis=0)
    regions = []
    for r in range(len(big)):
        members = graspable[region_of[graspable] == r]
        normals = _outward_normals(cloud, tree, held[sample_region == r], centre)
        regions.append(_summary(points[members], probability[members], normals))
    return regions, region_of
