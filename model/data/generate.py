"""Turn a class id and a seed into one labelled, normalised point cloud."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from model.data.objects import BUILDERS
from model.data.primitives import Part
from model.geometry.normalize import normalize_points

POINTS_PER_SHAPE = 2048


@dataclass
class Shape:
    """One sampled object: points in the unit sphere and the metres it came from."""

    class_id: int
    points: np.ndarray  # (N, 3) float32, unit sphere
    normals: np.ndarray  # (N, 3) float32
    labels: np.ndarray  # (N,) uint8 graspable flags
    centre: np.ndarray  # (3,) metres
    scale: float  # metres per unit
    params: dict


def build_parts(class_id: int, seed: int) -> tuple[list[Part], dict]:
    """The labelled sub-meshes of one object; the seed fixes every parameter."""
    rng = np.random.default_rng(seed)
    return BUILDERS[class_id](rng)


def combine(parts: list[Part]) -> tuple[trimesh.Trimesh, np.ndarray]:
    """One mesh and a graspable flag per face, so sampling by area covers all parts at once."""
    mesh = trimesh.util.concatenate([part.mesh for part in parts])
    face_labels = np.concatenate(
        [np.full(len(part.mesh.faces), part.graspable, dtype=np.uint8) for part in parts]
    )
    return mesh, face_labels


def sample_shape(class_id: int, seed: int, count: int = POINTS_PER_SHAPE) -> Shape:
    """Sample ``count`` points uniformly by area, each with its part label and face normal."""
    parts, params = build_parts(class_id, seed)
    mesh, face_labels = combine(parts)
    points, faces = trimesh.sample.sample_surface(mesh, count, seed=seed)
    unit, centre, scale = normalize_points(points)
    return Shape(
        class_id=class_id,
        points=unit,
        normals=mesh.face_normals[faces].astype(np.float32),
        labels=face_labels[faces],
        centre=centre,
        scale=scale,
        params=params,
    )
