"""The project's one point-cloud reader (PLY, PCD, NPY, NPZ, text) and its writers.

The PLY parser is our own rather than trimesh's: trimesh trusts the header's vertex count
(a header declaring 10^9 vertices over a few bytes allocates before it fails), drops custom
vertex properties such as ``label`` into raw metadata, and raises a variety of exception
types. Here every declared size is checked against the bytes present before anything is
allocated, and every failure is one ``PointCloudError``.
"""

from __future__ import annotations

import io
import zipfile
from dataclasses import dataclass

import numpy as np

from model.io.errors import PointCloudError
from model.io.pcd import looks_like_pcd, read_pcd

PLY_MAGIC = (b"ply\n", b"ply\r\n", b"ply\r")
NPY_MAGIC = b"\x93NUMPY"
ZIP_MAGIC = b"PK\x03\x04"
MAX_HEADER_BYTES = 1 << 20
DEFAULT_MAX_POINTS = 500_000
LABEL_NAMES = ("label", "graspable")

PLY_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}


@dataclass
class PointCloud:
    """Points as read: float32 (N, 3) and, when the file carries them, integer labels (N,)."""

    points: np.ndarray
    labels: np.ndarray | None
    format: str
    # what the reader changed and the client should know (e.g. NaN points of an organised PCD dropped)
    warnings: tuple[str, ...] = ()


def detect_format(data: bytes, filename: str | None = None) -> str:
    """``ply``, ``pcd``, ``npy``, ``npz`` or ``text`` from magic bytes; the extension only breaks ties."""
    if data.startswith(PLY_MAGIC):
        return "ply"
    if looks_like_pcd(data[:4096]):
        return "pcd"
    if data.startswith(NPY_MAGIC):
        return "npy"
    if data.startswith(ZIP_MAGIC):
        return "npz"
    head = data[:4096]
    ext = (filename or "").rsplit(".", 1)[-1].lower() if filename and "." in filename else ""
    if head and _looks_like_text(head):
        return "text"
    hint = f" (the name says .{ext})" if ext else ""
    raise PointCloudError(
        "unsupported_format",
        f"unrecognised point-cloud format{hint}: send PLY (ascii or binary), PCD, NPY (N x 3 or N x 4), "
        "NPZ with a 'points' array, or text with 'x y z [label]' per line",
    )


def _looks_like_text(head: bytes) -> bool:
    try:
        text = head.decode("ascii")
    except UnicodeDecodeError:
        return False
    allowed = set("0123456789+-.eEinfaINFA \t\r\n#,")
    body = "".join(line for line in text.splitlines() if not line.lstrip().startswith("#"))
    return bool(body.strip()) and all(ch in allowed for ch in body)


def read_point_cloud(data: bytes, filename: str | None = None, max_points: int = DEFAULT_MAX_POINTS) -> PointCloud:
    """Parse any supported format; raise ``PointCloudError`` for anything unusable."""
    if not data:
        raise PointCloudError("malformed", "the file is empty: upload a point cloud with at least one point")
    fmt = detect_format(data, filename)
    warnings: tuple[str, ...] = ()
    if fmt == "ply":
        points, labels = _read_ply(data, max_points)
    elif fmt == "pcd":
        pcd = read_pcd(data, max_points)
        points, labels = pcd.points, pcd.labels
        if pcd.dropped_nan:
            warnings = (
                f"dropped {pcd.dropped_nan} NaN point(s) of the PCD (pixels without a return); labels are for the other {len(points)}",
            )
    elif fmt == "npy":
        points, labels = _split_columns(_read_npy(data, max_points, "the NPY file"), "NPY")
    elif fmt == "npz":
        points, labels = _read_npz(data, max_points)
    else:
        points, labels = _read_text(data, max_points)
    points = _check_points(points)
    return PointCloud(points=points, labels=labels, format=fmt, warnings=warnings)


def read_labels(data: bytes, filename: str | None = None, max_points: int = DEFAULT_MAX_POINTS) -> np.ndarray:
    """A ground-truth label file: NPY (N,) or (N, 1), or text with one integer per line."""
    if not data:
        raise PointCloudError("invalid_labels", "the labels file is empty")
    if data.startswith(NPY_MAGIC):
        try:
            arr = _read_npy(data, max_points, "the labels NPY file")
        except PointCloudError as exc:
            kind = "too_many_points" if exc.kind == "too_many_points" else "invalid_labels"
            raise PointCloudError(kind, exc.message) from None
    elif _looks_like_text(data[:4096]):
        try:
            arr = np.array(data.decode("ascii").split(), dtype=np.float64)
        except ValueError:
            raise PointCloudError("invalid_labels", "the labels text must hold one number per line") from None
    else:
        raise PointCloudError("invalid_labels", "labels must be an NPY array or text with one label per line")
    if arr.ndim == 2 and arr.shape[1] == 1:
        arr = arr[:, 0]
    if arr.ndim != 1:
        raise PointCloudError("invalid_labels", f"labels must be one value per point, got an array of shape {arr.shape}")
    return _integer_labels(arr, "labels")


def _integer_labels(values: np.ndarray, what: str) -> np.ndarray:
    vals = np.asarray(values, dtype=np.float64)
    if not np.all(np.isfinite(vals)) or not np.all(vals == np.round(vals)):
        raise PointCloudError("invalid_labels", f"{what} must be whole numbers (0/1 graspable flags or part ids)")
    return vals.astype(np.int64)


def _check_points(points: np.ndarray) -> np.ndarray:
    if points.ndim != 2 or points.shape[1] != 3:
        raise PointCloudError("invalid_points", f"expected N x 3 coordinates, got shape {points.shape}")
    if len(points) == 0:
        raise PointCloudError("invalid_points", "the file holds no points")
    finite = np.isfinite(points).all(axis=1)
    if not finite.all():
        bad = np.flatnonzero(~finite)
        raise PointCloudError(
            "invalid_points",
            f"{len(bad)} point(s) have NaN or Inf coordinates (first at index {bad[0]}): remove them before uploading",
        )
    with np.errstate(over="ignore"):
        out = points.astype(np.float32)
    if not np.isfinite(out).all():
        raise PointCloudError("invalid_points", "coordinates overflow 32-bit floats: rescale the cloud (metres expected)")
    return out


def _split_columns(arr: np.ndarray, what: str) -> tuple[np.ndarray, np.ndarray | None]:
    if arr.ndim != 2 or arr.shape[1] not in (3, 4):
        raise PointCloudError("invalid_points", f"{what} array must be N x 3 (x y z) or N x 4 (x y z label), got shape {arr.shape}")
    points = arr[:, :3].astype(np.float64)
    labels = _integer_labels(arr[:, 3], f"the {what} label column") if arr.shape[1] == 4 else None
    return points, labels


def _read_npy(data: bytes, max_points: int, what: str) -> np.ndarray:
    """NPY with pickling disabled, and the declared shape checked against the bytes present."""
    stream = io.BytesIO(data)
    try:
        version = np.lib.format.read_magic(stream)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(stream, max_header_size=10_000)
        elif version in ((2, 0), (3, 0)):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(stream, max_header_size=10_000)
        else:
            raise ValueError(f"unknown NPY version {version}")
    except Exception as exc:  # numpy's header parser raises ValueError, SyntaxError, TokenError, ...
        raise PointCloudError("malformed", f"{what} has an unreadable header: {type(exc).__name__}") from None
    if dtype.hasobject or dtype.fields is not None or dtype.kind not in "fiub":
        raise PointCloudError(
            "invalid_points", f"{what} has dtype {dtype}; use a real numeric dtype such as float32 (objects are never unpickled)"
        )
    if len(shape) not in (1, 2) or any(s < 0 for s in shape):
        raise PointCloudError("invalid_points", f"{what} has shape {shape}; expected N x 3, N x 4 or N")
    rows = shape[0] if shape else 0
    if rows > max_points:
        raise PointCloudError("too_many_points", f"{what} holds {rows} points, over the limit of {max_points}")
    count = int(np.prod(shape, dtype=np.int64))
    needed = count * dtype.itemsize
    if needed > len(data) - stream.tell():
        raise PointCloudError(
            "malformed", f"{what} declares shape {shape} ({needed} bytes) but only {len(data) - stream.tell()} bytes follow"
        )
    arr = np.frombuffer(data, dtype=dtype, count=count, offset=stream.tell())
    arr = arr.reshape(shape, order="F" if fortran else "C")
    return np.ascontiguousarray(arr, dtype=np.float64) if arr.dtype.kind != "f" else np.ascontiguousarray(arr)


def _read_npz(data: bytes, max_points: int) -> tuple[np.ndarray, np.ndarray | None]:
    """NPZ members are decompressed with a hard byte cap, so a zip bomb cannot fill memory."""
    cap = max_points * 4 * 8 + 4096
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as zf:
            names = {n.removesuffix(".npy"): n for n in zf.namelist()}
            if "points" not in names:
                raise PointCloudError("invalid_points", f"the NPZ file needs a 'points' array; it has {sorted(names)}")

            def member(name: str) -> bytes:
                with zf.open(names[name]) as f:
                    raw = f.read(cap + 1)
                if len(raw) > cap:
                    raise PointCloudError("too_many_points", f"NPZ member '{name}' decompresses to over {cap} bytes")
                return raw

            points = _read_npy(member("points"), max_points, "the NPZ 'points' array")
            labels = None
            if "labels" in names:
                labels = _read_npy(member("labels"), max_points, "the NPZ 'labels' array")
    except zipfile.BadZipFile as exc:
        raise PointCloudError("malformed", f"the NPZ (zip) file is damaged: {exc}") from None
    except (zipfile.LargeZipFile, NotImplementedError, EOFError, OSError, RuntimeError) as exc:
        raise PointCloudError("malformed", f"the NPZ (zip) file cannot be read: {exc}") from None
    if points.ndim != 2 or points.shape[1] != 3:
        if points.ndim == 2 and points.shape[1] == 4 and labels is None:
            return _split_columns(points, "NPZ 'points'")
        raise PointCloudError("invalid_points", f"the NPZ 'points' array must be N x 3, got {points.shape}")
    if labels is not None:
        labels = _integer_labels(labels.reshape(-1), "the NPZ 'labels' array")
        if len(labels) != len(points):
            raise PointCloudError("invalid_labels", f"the NPZ has {len(points)} points but {len(labels)} labels")
    return points.astype(np.float64), labels


def _read_text(data: bytes, max_points: int) -> tuple[np.ndarray, np.ndarray | None]:
    try:
        text = data.decode("ascii")
    except UnicodeDecodeError:
        raise PointCloudError("unsupported_format", "the text file is not plain ASCII numbers") from None
    lines = [ln.split("#", 1)[0].replace(",", " ").split() for ln in text.splitlines()]
    rows = [ln for ln in lines if ln]
    if not rows:
        raise PointCloudError("invalid_points", "the text file holds no points")
    if len(rows) > max_points:
        raise PointCloudError("too_many_points", f"the text file holds {len(rows)} points, over the limit of {max_points}")
    width = len(rows[0])
    if width not in (3, 4, 6, 7) or any(len(r) != width for r in rows):
        raise PointCloudError(
            "malformed", "each text line must hold the same number of values: x y z, x y z label, x y z nx ny nz, or x y z nx ny nz label"
        )
    try:
        arr = np.array([float(v) for r in rows for v in r], dtype=np.float64).reshape(len(rows), width)
    except ValueError:
        raise PointCloudError("malformed", "the text file has a value that is not a number") from None
    labels = _integer_labels(arr[:, -1], "the text label column") if width in (4, 7) else None
    return arr[:, :3], labels


@dataclass
class _PlyElement:
    name: str
    count: int
    properties: list[tuple[str, str | None]]  # (name, dtype code) ; None marks a list property


def _parse_ply_header(data: bytes) -> tuple[str, list[_PlyElement], int]:
    end = data.find(b"end_header", 0, MAX_HEADER_BYTES)
    if end < 0:
        raise PointCloudError("malformed", "the PLY header has no 'end_header' line within its first 1 MiB")
    newline = data.find(b"\n", end)
    body_start = newline + 1 if newline >= 0 else len(data)
    try:
        header = data[:end].decode("ascii")
    except UnicodeDecodeError:
        raise PointCloudError("malformed", "the PLY header is not ASCII") from None
    fmt, elements = None, []
    for raw in header.splitlines()[1:]:
        words = raw.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format" and len(words) >= 2:
            fmt = words[1]
        elif words[0] == "element" and len(words) == 3:
            try:
                count = int(words[2])
            except ValueError:
                raise PointCloudError("malformed", f"PLY element count {words[2]!r} is not a number") from None
            if count < 0:
                raise PointCloudError("malformed", f"PLY element '{words[1]}' has a negative count")
            elements.append(_PlyElement(words[1], count, []))
        elif words[0] == "property" and elements:
            if len(words) == 5 and words[1] == "list":
                elements[-1].properties.append((words[4], None))
            elif len(words) == 3:
                if words[1] not in PLY_TYPES:
                    raise PointCloudError("malformed", f"PLY property type {words[1]!r} is not a PLY type")
                elements[-1].properties.append((words[2], PLY_TYPES[words[1]]))
            else:
                raise PointCloudError("malformed", f"cannot read PLY header line {raw.strip()[:80]!r}")
        else:
            raise PointCloudError("malformed", f"cannot read PLY header line {raw.strip()[:80]!r}")
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise PointCloudError("malformed", f"PLY format {fmt!r} is not ascii, binary_little_endian or binary_big_endian")
    return fmt, elements, body_start


def _read_ply(data: bytes, max_points: int) -> tuple[np.ndarray, np.ndarray | None]:
    fmt, elements, offset = _parse_ply_header(data)
    names = [e.name for e in elements]
    if "vertex" not in names:
        raise PointCloudError("invalid_points", "the PLY file has no 'vertex' element")
    position = names.index("vertex")
    vertex = elements[position]
    props = [p for p, _ in vertex.properties]
    if not {"x", "y", "z"} <= set(props):
        raise PointCloudError("invalid_points", f"PLY vertices need x, y and z properties; they have {props}")
    if any(code is None for _, code in vertex.properties):
        raise PointCloudError("malformed", "list properties on PLY vertices are not supported")
    if vertex.count > max_points:
        raise PointCloudError("too_many_points", f"the PLY file declares {vertex.count} vertices, over the limit of {max_points}")
    label_name = next((n for n in LABEL_NAMES if n in props), None)
    if fmt == "ascii":
        table = _ply_ascii_vertices(data, offset, elements[:position], vertex)
        columns = {p: table[:, i] for i, p in enumerate(props)}
    else:
        endian = "<" if fmt == "binary_little_endian" else ">"
        for before in elements[:position]:
            if any(code is None for _, code in before.properties):
                raise PointCloudError("malformed", f"PLY element '{before.name}' with list properties before the vertices is not supported")
            offset += before.count * np.dtype([(n, endian + c) for n, c in before.properties]).itemsize
        dtype = np.dtype([(n, endian + c) for n, c in vertex.properties])
        needed = vertex.count * dtype.itemsize
        if offset + needed > len(data):
            raise PointCloudError(
                "malformed",
                f"the PLY header declares {vertex.count} vertices ({needed} bytes) but only {max(len(data) - offset, 0)} "
                "bytes follow: the file is truncated or its header lies",
            )
        table = np.frombuffer(data, dtype=dtype, count=vertex.count, offset=offset)
        columns = {p: table[p].astype(np.float64) for p in props}
    points = np.stack([columns["x"], columns["y"], columns["z"]], axis=1)
    labels = _integer_labels(columns[label_name], f"the PLY '{label_name}' property") if label_name else None
    return points, labels


def _ply_ascii_vertices(data: bytes, offset: int, before: list[_PlyElement], vertex: _PlyElement) -> np.ndarray:
    skip = sum(e.count for e in before)
    body = data[offset:]
    lines = body.split(b"\n", skip + vertex.count)
    if len(lines) < skip + vertex.count:
        raise PointCloudError(
            "malformed", f"the PLY header declares {vertex.count} vertices but the body has only {max(len(lines) - skip, 0)} lines"
        )
    rows = lines[skip : skip + vertex.count]
    width = len(vertex.properties)
    try:
        values = np.array(b" ".join(rows).split(), dtype=np.float64)
    except ValueError:
        raise PointCloudError("malformed", "a PLY vertex line holds a value that is not a number") from None
    if values.size != width * vertex.count:
        raise PointCloudError("malformed", f"PLY vertex lines must hold {width} values each")
    return values.reshape(vertex.count, width)


def write_ply(
    points: np.ndarray,
    labels: np.ndarray | None = None,
    binary: bool = True,
    regions: np.ndarray | None = None,
    faces: np.ndarray | None = None,
) -> bytes:
    """A PLY of the points; with labels, a ``label`` property and the class table's colours; with
    regions, a ``region`` property (the grasp region's index, -1 outside every region); with
    faces (F, 3) vertex indices, a face element, so a labelled mesh opens as a mesh in a viewer."""
    from model.classes import label_rgb

    pts = np.asarray(points, dtype=np.float32)
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    if labels is not None:
        fields += [("label", "u1"), ("red", "u1"), ("green", "u1"), ("blue", "u1")]
    if regions is not None:
        fields += [("region", "<i2")]
    table = np.empty(len(pts), dtype=fields)
    if regions is not None:
        table["region"] = np.asarray(regions, dtype=np.int16)
    table["x"], table["y"], table["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
    if labels is not None:
        lab = np.asarray(labels).astype(np.uint8)
        colours = np.array([label_rgb(0), label_rgb(1)], dtype=np.uint8)[(lab > 0).astype(np.int64)]
        table["label"] = lab
        table["red"], table["green"], table["blue"] = colours[:, 0], colours[:, 1], colours[:, 2]
    ply_names = {"<f4": "float", "u1": "uchar", "<i2": "short"}
    header = [
        "ply",
        f"format {'binary_little_endian' if binary else 'ascii'} 1.0",
        "comment written by graspseg",
        f"element vertex {len(pts)}",
    ]
    header += [f"property {ply_names[t]} {n}" for n, t in fields]
    tris = None
    if faces is not None:
        tris = np.empty(len(faces), dtype=[("count", "u1"), ("vertices", "<i4", (3,))])
        tris["count"], tris["vertices"] = 3, np.asarray(faces, dtype=np.int32)
        header += [f"element face {len(tris)}", "property list uchar int vertex_indices"]
    header.append("end_header")
    head = ("\n".join(header) + "\n").encode("ascii")
    if binary:
        return head + table.tobytes() + (tris.tobytes() if tris is not None else b"")
    lines = []
    for row in table:
        lines.append(" ".join(repr(float(v)) if i < 3 else str(int(v)) for i, v in enumerate(row)))
    if tris is not None:
        lines += [f"3 {a} {b} {c}" for a, b, c in tris["vertices"]]
    return head + ("\n".join(lines) + "\n").encode("ascii")


def write_npy(points: np.ndarray, labels: np.ndarray | None = None) -> bytes:
    """An NPY of N x 3 points, or N x 4 with the label as the last column."""
    arr = np.asarray(points, dtype=np.float32)
    if labels is not None:
        arr = np.concatenate([arr, np.asarray(labels, dtype=np.float32)[:, None]], axis=1)
    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=False)
    return buf.getvalue()
