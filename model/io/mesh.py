"""Mesh uploads (PLY with faces, OBJ, STL, OFF, GLB), read with trimesh after their declared sizes
have been checked, and sampled by area to the points the network sees.

A mesh's vertices are not a sample of its surface (a mug's flat bottom has a few vertices, its
handle's bend hundreds), so the service samples the surface by area, deterministically, segments
those points, and gives every vertex and every face the label of its nearest sample. trimesh
parses the formats but trusts their headers; here each format's counts are read first and held
to the limits before trimesh allocates anything (a GLB or OBJ declaring 10^9 faces is refused).
"""

from __future__ import annotations

import io
import json
import struct
from dataclasses import dataclass

import numpy as np

from model.io.errors import PointCloudError

SAMPLE_SEED = 2048
GLB_MAGIC = b"glTF"
MAX_GLB_JSON_BYTES = 1 << 20
FACES_PER_POINT = 2  # faces allowed per point of the point limit: a closed mesh has about two per vertex


@dataclass
class Mesh:
    """Vertices (V, 3) float64 and triangles (F, 3) int64 (a PLY's vertex labels are read by the
    point-cloud reader, the one label reader)."""

    vertices: np.ndarray
    faces: np.ndarray
    format: str

    def sample(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        """``count`` points spread by area (fixed seed: the same mesh gives the same answer), and the face of each."""
        import trimesh

        mesh = trimesh.Trimesh(self.vertices, self.faces, process=False)
        points, face_index = trimesh.sample.sample_surface(mesh, count, seed=SAMPLE_SEED)
        return np.asarray(points, dtype=np.float32), np.asarray(face_index, dtype=np.int64)


def _ply_faces(head: bytes) -> int | None:
    """The face count a PLY header declares, or None when it has no face element."""
    end = head.find(b"end_header")
    for line in head[: end if end >= 0 else len(head)].splitlines():
        words = line.split()
        if len(words) == 3 and words[0] == b"element" and words[1] == b"face":
            try:
                return int(words[2])
            except ValueError:
                return None
    return None


def mesh_format(data: bytes, filename: str | None = None) -> str | None:
    """``ply`` (with faces), ``glb``, ``off``, ``stl`` or ``obj`` from the content; None for a point cloud."""
    head = data[:4096]
    if head.startswith(b"ply"):
        faces = _ply_faces(data[: 1 << 16])
        return "ply" if faces else None
    if head.startswith(GLB_MAGIC):
        return "glb"
    if head.split(b"\n", 1)[0].strip() in (b"OFF", b"COFF", b"NOFF"):
        return "off"
    if head.lstrip().startswith(b"solid") and b"facet" in head:
        return "stl"
    if len(data) >= 84 and 84 + 50 * struct.unpack("<I", data[80:84])[0] == len(data):
        return "stl"  # binary STL: an 80-byte header, a triangle count, 50 bytes a triangle
    if len(data) >= 84 and (filename or "").lower().endswith(".stl"):
        return "stl"  # named STL whose count and size disagree: read it, to refuse it with a reason
    lines = head.splitlines()
    if any(ln.startswith(b"v ") for ln in lines) and (any(ln.startswith(b"f ") for ln in lines) or b"\nf " in data):
        return "obj"
    return None


def _declared(data: bytes, fmt: str) -> tuple[int, int]:
    """(vertices, faces) as the file declares them, read without parsing its body."""
    if fmt == "ply":
        vertices = 0
        for line in data[: data.find(b"end_header")].splitlines():
            words = line.split()
            if len(words) == 3 and words[:2] == [b"element", b"vertex"]:
                vertices = int(words[2]) if words[2].isdigit() else -1
        return vertices, _ply_faces(data[: 1 << 16]) or 0
    if fmt == "stl":
        if data[:4096].lstrip().startswith(b"solid") and b"facet" in data[:4096]:
            faces = data.count(b"facet normal")
        else:
            faces = struct.unpack("<I", data[80:84])[0]
        return 3 * faces, faces
    if fmt == "off":
        words = b" ".join(ln for ln in data[:4096].splitlines()[1:] if ln.strip() and not ln.lstrip().startswith(b"#")).split()
        try:
            return int(words[0]), int(words[1])
        except (IndexError, ValueError):
            raise PointCloudError("malformed", "the OFF header must give 'vertices faces edges' counts on its second line") from None
    if fmt == "obj":
        return data.count(b"\nv ") + data.startswith(b"v "), data.count(b"\nf ") + data.startswith(b"f ")
    return _glb_declared(data)


def _glb_declared(data: bytes) -> tuple[int, int]:
    """Vertices and triangles a GLB's accessors declare, with its chunk sizes checked."""
    if len(data) < 20:
        raise PointCloudError("malformed", "the GLB file is truncated before its first chunk")
    _, version, length = struct.unpack("<4sII", data[:12])
    if version != 2 or length != len(data):
        raise PointCloudError("malformed", f"the GLB header says version {version}, {length} bytes; got {len(data)} bytes")
    json_length, json_type = struct.unpack("<II", data[12:20])
    if json_type != 0x4E4F534A or json_length > MAX_GLB_JSON_BYTES or 20 + json_length > len(data):
        raise PointCloudError("malformed", "the GLB's first chunk must be its JSON, under 1 MiB and inside the file")
    try:
        gltf = json.loads(data[20 : 20 + json_length])
        accessors = gltf.get("accessors", [])
        vertices = faces = 0
        for mesh in gltf.get("meshes", []):
            for primitive in mesh.get("primitives", []):
                position = accessors[primitive["attributes"]["POSITION"]]
                vertices += int(position["count"])
                index = primitive.get("indices")
                faces += int(accessors[index]["count"]) // 3 if index is not None else int(position["count"]) // 3
        binary = len(data) - 20 - json_length - 8
        for view in gltf.get("bufferViews", []):
            if int(view.get("byteOffset", 0)) + int(view["byteLength"]) > max(binary, 0):
                raise PointCloudError("malformed", "a GLB buffer view reaches past the file's binary chunk")
    except PointCloudError:
        raise
    except (ValueError, KeyError, IndexError, TypeError):
        raise PointCloudError("malformed", "the GLB's JSON chunk is not a readable glTF (meshes, accessors, bufferViews)") from None
    return vertices, faces


def read_mesh(data: bytes, fmt: str, max_points: int) -> Mesh:
    """A mesh upload as vertices and triangles, its counts held to ``max_points`` first."""
    import trimesh

    vertices, faces = _declared(data, fmt)
    if vertices < 0 or faces < 0:
        raise PointCloudError("malformed", f"the {fmt.upper()} file declares a negative count")
    if vertices > max_points or faces > FACES_PER_POINT * max_points:
        limits = f"the limits are {max_points} and {FACES_PER_POINT * max_points}"
        raise PointCloudError("too_many_points", f"the {fmt.upper()} file declares {vertices} vertices and {faces} faces; {limits}")
    binary_stl = fmt == "stl" and not (data[:4096].lstrip().startswith(b"solid") and b"facet" in data[:4096])
    if binary_stl and 84 + 50 * faces != len(data):
        raise PointCloudError("malformed", f"the binary STL declares {faces} triangles ({84 + 50 * faces} bytes) but has {len(data)} bytes")
    try:
        loaded = trimesh.load(io.BytesIO(data), file_type=fmt, force="mesh", process=False)
        verts = np.asarray(loaded.vertices, dtype=np.float64)
        tris = np.asarray(loaded.faces, dtype=np.int64)
    except Exception as exc:  # noqa: BLE001  (trimesh's loaders raise many types for bad files)
        raise PointCloudError(
            "malformed", f"the {fmt.upper()} mesh cannot be read ({type(exc).__name__}): check the file is complete"
        ) from None
    if len(verts) > max_points or len(tris) > FACES_PER_POINT * max_points:
        raise PointCloudError(
            "too_many_points", f"the mesh holds {len(verts)} vertices and {len(tris)} faces; the limit is {max_points} vertices"
        )
    if len(tris) == 0 or tris.ndim != 2 or tris.shape[1] != 3:
        raise PointCloudError("invalid_points", f"the {fmt.upper()} file has no triangles: send its faces, or its points as a point cloud")
    if tris.min() < 0 or tris.max() >= len(verts):
        raise PointCloudError("malformed", "a face refers to a vertex the mesh does not have")
    if not np.isfinite(verts).all():
        raise PointCloudError("invalid_points", "the mesh has NaN or Inf vertex coordinates: remove them before uploading")
    edges = verts[tris[:, 1:]] - verts[tris[:, :1]]
    if float(np.linalg.norm(np.cross(edges[:, 0], edges[:, 1]), axis=1).sum()) <= 1e-18:
        raise PointCloudError("invalid_points", "every face of the mesh has zero area: send a mesh with a surface")
    return Mesh(vertices=verts, faces=tris, format=fmt)
