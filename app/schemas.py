"""Response schemas: the contract clients are written against (names must not change)."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import BaseModel, Field

from model.card import ModelCard
from model.classes import ObjectClass
from model.pipeline import RequestResult


class IoU(BaseModel):
    graspable: float = Field(description="IoU of the graspable part, 0..1")
    non_graspable: float = Field(description="IoU of the non-graspable part, 0..1")
    mean: float = Field(description="mean of the two part IoUs (the paper's per-object IoU)")


class Timings(BaseModel):
    parse: float
    mesh: float
    model: float
    regions: float = Field(description="splitting the graspable points into grasp regions")
    total: float


class GraspRegionOut(BaseModel):
    """One graspable piece (a handle, one ring, one temple), in the upload's frame and units."""

    point_count: int
    grasp_point: list[float] = Field(description="the region's own point nearest its centroid: a point on the part to grasp at")
    centroid: list[float] = Field(description="mean of the region's points (inside a handle's or a ring's hole)")
    axes: list[list[float]] = Field(description="unit principal axes (PCA), longest extent first; a gripper closes across the last")
    extents: list[float] = Field(description="the region's length along each axis")
    approach: list[float] = Field(description="unit mean outward surface normal: the direction to approach from")
    mean_probability: float


class ModelRef(BaseModel):
    name: str
    version: str
    sha256: str


class Smoothing(BaseModel):
    k: int = Field(description="mesh neighbours averaged")
    blend: float = Field(description="weight on the neighbours' mean, 0 to 1")
    rounds: int = Field(description="times the blend is repeated")


class SegmentResponse(BaseModel):
    class_id: int
    class_name: str
    num_points: int = Field(description="points received")
    labels: list[int] = Field(description="one 0/1 graspable flag per received point, in the order received")
    graspable_probability: list[float]
    graspable_fraction: float
    iou: IoU | None = Field(description="null unless the upload carries ground truth")
    timings_ms: Timings
    model: ModelRef
    neighbourhood: str = Field(description="'mesh', or 'knn' when the cloud could not be meshed")
    orientation: Literal["up", "any"] = Field(description="the orientation the request declared")
    up: list[float] = Field(
        description="the up direction the labels were computed for, a unit vector in the upload's frame: "
        "[0, 0, 1] for orientation=up (for a class the weights lay flat, such as a knife sent standing on its edge, "
        "the thinnest axis it was laid on), the one found for orientation=any"
    )
    views: int = Field(1, description="test-time views averaged into the labels (1: the network's frame alone)")
    fills: int = Field(
        1,
        description="fills of an upload smaller than the network's point count averaged into the labels, as the weights "
        "card gives the class (1 for an upload of the network's count or more)",
    )
    smoothing: Smoothing | None = Field(
        None,
        description="the smoothing along the mesh applied to the probabilities after the network, as the weights card "
        "names it: each point blended with the mean of its first k mesh neighbours; null when none",
    )
    warnings: list[str] = Field(default_factory=list)
    grasp_regions: list[GraspRegionOut] = Field(
        default_factory=list,
        description="the graspable points split into pieces a gripper can take (one mug handle, two scissor rings), largest first",
    )
    face_labels: list[int] | None = Field(
        None, description="a mesh upload only: one 0/1 graspable flag per face, in the file's face order (labels are then per vertex)"
    )
    points: list[list[float]] | None = Field(
        None, description="the received points as [x, y, z], in the upload's frame and order: only with ?include_points=true"
    )

    model_config = {
        "json_schema_extra": {
            "examples": [
                {
                    "class_id": 4,
                    "class_name": "mug",
                    "num_points": 4,
                    "labels": [0, 0, 1, 1],
                    "graspable_probability": [0.02, 0.1, 0.97, 0.88],
                    "graspable_fraction": 0.5,
                    "iou": {"graspable": 1.0, "non_graspable": 1.0, "mean": 1.0},
                    "timings_ms": {"parse": 0.4, "mesh": 41.0, "model": 180.0, "total": 230.0},
                    "model": {"name": "graspseg-enhanced-dgcnn", "version": "1.0.0", "sha256": "…"},
                    "neighbourhood": "mesh",
                    "orientation": "up",
                    "up": [0.0, 0.0, 1.0],
                    "views": 1,
                    "fills": 1,
                    "smoothing": {"k": 20, "blend": 0.7, "rounds": 1},
                    "warnings": [],
                }
            ]
        }
    }


class ErrorResponse(BaseModel):
    error: str = Field(description="stable machine-readable code")
    detail: str = Field(description="what is wrong and how to fix it")

    model_config = {"json_schema_extra": {"examples": [{"error": "invalid_class", "detail": "unknown class 'cup'; ..."}]}}


class Status(BaseModel):
    status: str


class ClassInfo(BaseModel):
    id: int
    name: str
    graspable: str
    non_graspable: str
    part_ids: list[int]


def segment_response(
    result: RequestResult, cls: ObjectClass, card: ModelCard, total_ms: float, include_points: bool = False
) -> SegmentResponse:
    """The JSON answer for one segmented upload (numpy does the per-point rounding: for 200,000
    points a Python loop over them cost more than the network)."""
    seg = result.segmentation
    return SegmentResponse(
        class_id=cls.id,
        class_name=cls.name,
        num_points=len(seg.labels),
        labels=seg.labels.tolist(),
        graspable_probability=np.round(seg.probability.astype(np.float64), 4).tolist(),
        graspable_fraction=float(seg.labels.mean()),
        iou=IoU(graspable=result.iou.graspable, non_graspable=result.iou.non_graspable, mean=result.iou.mean) if result.iou else None,
        # hundredths of a millisecond: finer digits are timer noise
        timings_ms=Timings(
            parse=round(result.timings_ms["parse"], 2),
            mesh=round(result.timings_ms["mesh"], 2),
            model=round(result.timings_ms["model"], 2),
            regions=round(result.timings_ms["regions"], 2),
            total=round(total_ms, 2),
        ),
        model=ModelRef(name=card.name, version=card.version, sha256=card.sha256),
        neighbourhood=seg.neighbourhood,
        orientation=result.orientation,
        up=[round(v, 4) for v in seg.up],
        views=seg.views,
        fills=seg.fills,
        smoothing=Smoothing(**seg.smoothing.as_card()) if seg.smoothing else None,
        warnings=list(result.warnings),
        grasp_regions=[
            GraspRegionOut(
                point_count=r.point_count,
                grasp_point=list(r.grasp_point),
                centroid=list(r.centroid),
                axes=[list(a) for a in r.axes],
                extents=list(r.extents),
                approach=list(r.approach),
                mean_probability=r.mean_probability,
            )
            for r in result.regions
        ],
        points=result.points.astype(np.float64).round(6).tolist() if include_points else None,
        face_labels=result.face_labels.tolist() if result.face_labels is not None else None,
    )
