"""Turn a class id and a seed into one labelled, normalised point cloud."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import trimesh

from model.data.objects import BUILDERS
from model.data.primitives import Part
from model.geometry.normalize import normalize_points

if TYPE_CHECKING:
    import manifold3d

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
    hidden_share: float  # share of the parts' area hidden inside another part, left out
    joined: bool  # False: the parts could not be joined and hidden faces were sampled too


def build_parts(class_id: int, seed: int) -> tuple[list[Part], dict]:
    """The labelled sub-meshes of one object; the seed fixes every parameter."""
    rng = np.random.default_rng(seed)
    return BUILDERS[class_id](rng)


class Surface(NamedTuple):
    """An object's mesh, a graspable flag per face, and whether the parts could be joined
    (False: the plain concatenation, hidden faces and all)."""

    mesh: trimesh.Trimesh
    face_labels: np.ndarray
    joined: bool


def combine(parts: list[Part]) -> Surface:
    """One mesh of the object's outer surface and a graspable flag per face, so sampling by
    area covers all parts at once and only where a sensor could see.

    The parts are built to overlap (a mug handle's ends sit inside the wall, a scissor blade
    inside the ring's shank, headphone cups over the yokes, temples in the end pieces):
    concatenated as they are, 9-25 % of the area of eyeglasses, headphones and scissors (and a
    tenth of a mug handle's) lies inside another part, and points sampled there carry a label
    that no geometry can tell, a few millimetres from points of the other part. So the parts are
    joined by a boolean union (manifold3d, which keeps each triangle's source through
    ``face_id``); a set of parts it cannot join falls back to the plain concatenation.
    """
    joined = _union(parts)
    if joined is not None:
        return Surface(*joined, joined=True)
    return Surface(*_concatenate(parts), joined=False)


def _concatenate(parts: list[Part]) -> tuple[trimesh.Trimesh, np.ndarray]:
    mesh = trimesh.util.concatenate([part.mesh for part in parts])
    face_labels = np.concatenate([np.full(len(part.mesh.faces), part.graspable, dtype=np.uint8) for part in parts])
    return mesh, face_labels


def _solid(mesh: trimesh.Trimesh, face_labels: np.ndarray) -> manifold3d.Manifold | None:
    """The mesh as a manifold3d solid whose triangles carry their labels, or None when it is not
    a closed, oriented surface."""
    import manifold3d

    try:
        return manifold3d.Manifold(
            manifold3d.Mesh(
                vert_properties=np.asarray(mesh.vertices, dtype=np.float32),
                tri_verts=np.asarray(mesh.faces, dtype=np.uint32),
                face_id=np.asarray(face_labels).astype(np.uint32),
            )
        )
    except manifold3d.ManifoldError:
        return None


def _union(parts: list[Part]) -> tuple[trimesh.Trimesh, np.ndarray] | None:
    """The boolean union of the parts, or None when they do not make closed solids.

    A part that is a solid on its own stays one. The others are joined with each other first,
    by merging their vertices: a bottle's body and cap are each open and close only together,
    along the neck's rim. (Merging every part would weld a scissor layer to the one it rests on
    along their shared face, and pinch a ring whose outline touches itself: neither is a solid.)
    """
    import manifold3d

    solids, open_parts = [], []
    for part in parts:
        one = _solid(part.mesh, np.full(len(part.mesh.faces), part.graspable))
        if one is None:
            open_parts.append(part)
        else:
            solids.append(one)
    if open_parts:
        mesh, labels = _concatenate(open_parts)
        mesh = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
        mesh.merge_vertices()
        for faces in trimesh.graph.connected_components(mesh.face_adjacency, nodes=np.arange(len(mesh.faces))):
            faces = np.sort(np.asarray(faces))
            one = _solid(mesh.submesh([faces], append=True), labels[faces])
            if one is None:
                return None
            solids.append(one)
    union = manifold3d.Manifold.batch_boolean(solids, manifold3d.OpType.Add).to_mesh()
    joined = trimesh.Trimesh(np.asarray(union.vert_properties, dtype=np.float64)[:, :3], np.asarray(union.tri_verts), process=False)
    face_labels = np.asarray(union.face_id).astype(np.uint8)
    if set(np.unique(face_labels)) != {0, 1}:
        return None
    return joined, face_labels


def sample_shape(class_id: int, seed: int, count: int = POINTS_PER_SHAPE) -> Shape:
    """Sample ``count`` points uniformly by area, each with its part label and face normal."""
    parts, params = build_parts(class_id, seed)
    surface = combine(parts)
    points, faces = trimesh.sample.sample_surface(surface.mesh, count, seed=seed)
    unit, centre, scale = normalize_points(points)
    return Shape(
        class_id=class_id,
        points=unit,
        normals=surface.mesh.face_normals[faces].astype(np.float32),
        labels=surface.face_labels[faces],
        centre=centre,
        scale=scale,
        params=params,
        hidden_share=max(0.0, 1.0 - surface.mesh.area / sum(part.mesh.area for part in parts)),
        joined=surface.joined,
    )
