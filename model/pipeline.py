"""One segmentation request end to end, minus HTTP: bytes in, labels, IoU and timings out.

The service calls this in a worker thread; the benchmark and the smoke tests call it directly,
so what is measured is what is served.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import cKDTree

from model.classes import ObjectClass
from model.geometry.regions import GraspRegion, grasp_regions
from model.inference import Segmentation, Segmenter
from model.io.errors import PointCloudError
from model.io.labels import graspable_flags
from model.io.mesh import mesh_format, read_mesh
from model.io.pointcloud import read_labels, read_point_cloud
from model.metrics import ObjectIoU, object_iou


@dataclass
class RequestResult:
    points: np.ndarray
    segmentation: Segmentation
    iou: ObjectIoU | None
    timings_ms: dict[str, float]
    orientation: str = "up"
    # what the reader and the segmenter want the client to know, in that order
    warnings: tuple[str, ...] = ()
    # the graspable pieces (model.geometry.regions) and each received point's region, -1 for none
    regions: tuple[GraspRegion, ...] = ()
    region_of: np.ndarray | None = None
    # a mesh upload's label per face (its nearest surface sample's) and its triangles, None for point clouds
    face_labels: np.ndarray | None = None
    faces: np.ndarray | None = None


def segment_upload(
    segmenter: Segmenter,
    cls: ObjectClass,
    data: bytes,
    filename: str | None,
    labels_data: bytes | None = None,
    labels_filename: str | None = None,
    min_points: int = 64,
    max_points: int = 500_000,
    orientation: str = "up",
    views: int = 1,
) -> RequestResult:
    """Parse, validate, segment and score one upload; every bad input is a ``PointCloudError``.
    A mesh is sampled by area and answered per vertex, with ``face_labels`` per face."""
    t0 = time.perf_counter()
    fmt = mesh_format(data, filename)
    if fmt is not None:
        return _segment_mesh(segmenter, cls, data, fmt, labels_data, labels_filename, min_points, max_points, orientation, views, t0)
    cloud = read_point_cloud(data, filename, max_points=max_points)
    truth = cloud.labels
    if labels_data is not None:
        truth = read_labels(labels_data, labels_filename, max_points=max_points)
    return segment_cloud(
        segmenter, cls, cloud.points, truth, min_points, orientation, views, cloud.warnings, parse_ms=1000 * (time.perf_counter() - t0)
    )


def _segment_mesh(
    segmenter: Segmenter,
    cls: ObjectClass,
    data: bytes,
    fmt: str,
    labels_data: bytes | None,
    labels_filename: str | None,
    min_points: int,
    max_points: int,
    orientation: str,
    views: int,
    t0: float,
) -> RequestResult:
    """Sample the surface, segment the samples, and give each vertex and face its nearest sample's label."""
    mesh = read_mesh(data, fmt, max_points)
    truth = read_point_cloud(data, "mesh.ply").labels if fmt == "ply" else None
    if labels_data is not None:
        truth = read_labels(labels_data, labels_filename, max_points=max_points)
    if truth is not None and len(truth) != len(mesh.vertices):
        raise PointCloudError("invalid_labels", f"got {len(truth)} labels for a mesh of {len(mesh.vertices)} vertices: send one per vertex")
    samples, _ = mesh.sample(segmenter.points)
    parse_ms = 1000 * (time.perf_counter() - t0)
    sampled = segment_cloud(segmenter, cls, samples, None, min_points, orientation, views, parse_ms=parse_ms)
    seg = sampled.segmentation
    tree = cKDTree(samples)
    vertex = tree.query(mesh.vertices, k=1)[1]
    face = tree.query(mesh.vertices[mesh.faces].mean(axis=1), k=1)[1]
    labels = seg.labels[vertex]
    flags = graspable_flags(truth, cls.id) if truth is not None else None
    return replace(
        sampled,
        points=mesh.vertices.astype(np.float32),
        segmentation=replace(seg, labels=labels, probability=seg.probability[vertex]),
        iou=object_iou(labels, flags) if flags is not None else None,
        region_of=sampled.region_of[vertex],
        face_labels=seg.labels[face],
        faces=mesh.faces,
        warnings=sampled.warnings + (f"a mesh ({fmt.upper()}): its surface was sampled at {len(samples)} points; labels are per vertex",),
    )


def segment_cloud(
    segmenter: Segmenter,
    cls: ObjectClass,
    points: np.ndarray,
    truth: np.ndarray | None = None,
    min_points: int = 64,
    orientation: str = "up",
    views: int = 1,
    warnings: tuple[str, ...] = (),
    parse_ms: float = 0.0,
) -> RequestResult:
    """Validate, segment and score points already read (an upload, or the tensors of an Open
    Inference Protocol request): float32 (N, 3) and optional labels (N,)."""
    t1 = time.perf_counter()
    n = len(points)
    if n < min_points:
        raise PointCloudError("invalid_points", f"the cloud has {n} points; send at least {min_points}")
    if float(np.ptp(points, axis=0).max()) <= 1e-9:
        raise PointCloudError("invalid_points", f"all {n} points coincide: send a scan of the object's surface")
    if truth is not None:
        if len(truth) != n:
            raise PointCloudError("invalid_labels", f"got {len(truth)} labels for {n} points: send one label per point")
        truth = graspable_flags(truth, cls.id)
    seg = segmenter.segment(points, cls.id, orientation, views)
    t2 = time.perf_counter()
    regions, region_of = grasp_regions(points, seg.labels, seg.probability, cls.grasp_regions)
    t3 = time.perf_counter()
    iou = object_iou(seg.labels, truth) if truth is not None else None
    timings = {
        "parse": parse_ms,
        "mesh": seg.timings_ms["mesh"],
        "model": seg.timings_ms["model"],
        "resample": seg.timings_ms["resample"],
        "carry_back": seg.timings_ms["carry_back"],
        "segment": 1000 * (t2 - t1),
        "regions": 1000 * (t3 - t2),
    }
    warnings = warnings + ((seg.fallback_reason,) if seg.fallback_reason else ())
    return RequestResult(
        points=points,
        segmentation=seg,
        iou=iou,
        timings_ms=timings,
        orientation=orientation,
        warnings=warnings,
        regions=tuple(regions),
        region_of=region_of,
    )
