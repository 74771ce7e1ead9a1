"""Mesh building blocks for the procedural objects, each returning a watertight-ish trimesh.

Revolved profiles and extrusions come straight from ``trimesh.creation``; the tube is our own
because trimesh's ``sweep_polygon`` does not join a closed path (eyeglass rims) and needs a
polygon triangulator for its caps, while a tube needs neither.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh
from shapely.geometry import Polygon


@dataclass
class Part:
    """A sub-mesh and the graspable flag every point sampled from it inherits."""

    mesh: trimesh.Trimesh
    graspable: int


def revolve(profile_rz: np.ndarray, sections: int = 48) -> trimesh.Trimesh:
    """Revolve a (radius, height) polyline about the z axis (bottles, mug bodies, caps)."""
    return trimesh.creation.revolve(np.asarray(profile_rz, dtype=np.float64), sections=sections)


def extrude(outline_xy: np.ndarray, thickness: float, z0: float = 0.0) -> trimesh.Trimesh:
    """Extrude a closed 2-D outline along z, centred on z0 (blades, scissor loops)."""
    polygon = Polygon(outline_xy).buffer(0)
    return extrude_polygon(polygon, thickness, z0)


def extrude_polygon(polygon: Polygon, thickness: float, z0: float = 0.0) -> trimesh.Trimesh:
    """Extrude a shapely polygon (holes allowed) along z, centred on z0."""
    mesh = trimesh.creation.extrude_polygon(polygon, thickness)
    mesh.apply_translation([0.0, 0.0, z0 - thickness / 2.0])
    return mesh


def _frames(path: np.ndarray, closed: bool) -> tuple[np.ndarray, np.ndarray]:
    """Parallel-transported normal/binormal pairs, so tubes do not twist along a curve."""
    if closed:
        tangents = np.roll(path, -1, axis=0) - np.roll(path, 1, axis=0)
    else:
        tangents = np.gradient(path, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True) + 1e-12
    seed = np.array([0.0, 0.0, 1.0])
    if abs(tangents[0] @ seed) > 0.9:
        seed = np.array([1.0, 0.0, 0.0])
    normal = np.cross(tangents[0], seed)
    normal /= np.linalg.norm(normal)
    normals = np.empty_like(path)
    for i, t in enumerate(tangents):
        normal = normal - (normal @ t) * t
        normal /= np.linalg.norm(normal) + 1e-12
        normals[i] = normal
    binormals = np.cross(tangents, normals)
    return normals, binormals


def tube(
    path: np.ndarray,
    radius: float,
    closed: bool = False,
    sides: int = 12,
    aspect: float = 1.0,
) -> trimesh.Trimesh:
    """Sweep an ellipse (radius along the normal, radius * aspect along the binormal) on a path.

    ``aspect`` flattens the section: a headband is a flat strap, a temple a round wire.
    """
    path = np.asarray(path, dtype=np.float64)
    m = len(path)
    normals, binormals = _frames(path, closed)
    angles = np.linspace(0.0, 2.0 * np.pi, sides, endpoint=False)
    ring = (
        path[:, None, :]
        + radius * np.cos(angles)[None, :, None] * normals[:, None, :]
        + radius * aspect * np.sin(angles)[None, :, None] * binormals[:, None, :]
    )
    vertices = ring.reshape(-1, 3)
    faces = []
    rows = m if closed else m - 1
    for i in range(rows):
        j = (i + 1) % m
        for s in range(sides):
            t = (s + 1) % sides
            a, b, c, d = i * sides + s, i * sides + t, j * sides + t, j * sides + s
            faces.append((a, b, c))
            faces.append((a, c, d))
    if not closed:
        start = len(vertices)
        vertices = np.vstack([vertices, path[0], path[-1]])
        for s in range(sides):
            t = (s + 1) % sides
            faces.append((start, t, s))
            last = (m - 1) * sides
            faces.append((start + 1, last + s, last + t))
    mesh = trimesh.Trimesh(vertices=vertices, faces=np.asarray(faces), process=True)
    mesh.fix_normals()
    return mesh


def power(base: np.ndarray, exponent: float) -> np.ndarray:
    """``base ** exponent`` through the C library's pow, element by element, so that the same
    seed builds the same object on every x86 CPU. numpy's AVX-512 code rounds some powers
    otherwise than its AVX2 code (which calls the C library), and a last-bit difference in an
    outline can flip a shapely union or a triangulation: with ``**``, the same seeds gave other
    scissors and eyeglasses on the two (tests/model/data/test_generate.py keeps such seeds)."""
    values = np.asarray(base, dtype=np.float64)
    out = np.fromiter((math.pow(v, exponent) for v in values.ravel()), dtype=np.float64, count=values.size)
    return out.reshape(values.shape)


def superellipse(width: float, height: float, exponent: float, n: int = 64) -> np.ndarray:
    """Closed 2-D outline between an ellipse (exponent 2) and a rounded rectangle (large)."""
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    c, s = np.cos(t), np.sin(t)
    x = 0.5 * width * np.sign(c) * power(np.abs(c), 2.0 / exponent)
    y = 0.5 * height * np.sign(s) * power(np.abs(s), 2.0 / exponent)
    return np.stack([x, y], axis=1)


def rotation(axis: str, angle: float) -> np.ndarray:
    """A 4x4 rotation about a coordinate axis through the origin."""
    direction = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1]}[axis]
    return trimesh.transformations.rotation_matrix(angle, direction)
