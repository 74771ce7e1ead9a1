"""PCD files (the Point Cloud Library's format, what most robot perception code writes), read
with pypcd4 after the header's sizes have been checked against the bytes present.

pypcd4 parses all three encodings (``ascii``, ``binary``, ``binary_compressed``) but trusts the
header: a header that declares 10^9 points over a few bytes, or a compressed block that claims
a gigabyte, allocates before it fails. So the header is parsed first (with pypcd4's own header
parser), every declared size is checked against the upload and the caller's point limit, and
only then does pypcd4 read the data. Every failure is one ``PointCloudError``.

Organised clouds (``HEIGHT`` > 1, from depth cameras) mark pixels without a return as NaN: those
points are dropped and counted, since they carry no surface.
"""

from __future__ import annotations

import io
import struct
from dataclasses import dataclass

import numpy as np
from pydantic import ValidationError
from pypcd4 import PointCloud as PcdCloud
from pypcd4.pypcd4 import MetaData

from model.io.errors import PointCloudError

MAX_HEADER_LINES = 64
MAX_HEADER_BYTES = 1 << 16
LABEL_FIELDS = ("label", "graspable")
KEYWORDS = (b"VERSION", b"FIELDS", b"SIZE", b"TYPE", b"COUNT", b"WIDTH", b"HEIGHT", b"VIEWPOINT", b"POINTS", b"DATA")


@dataclass
class PcdPoints:
    """x y z (float64), labels when the file has a label field, and how many NaN points were dropped."""

    points: np.ndarray
    labels: np.ndarray | None
    dropped_nan: int


def looks_like_pcd(head: bytes) -> bool:
    """A PCD header: optional ``#`` comments, then its keywords (``VERSION`` or ``FIELDS`` first)."""
    for line in head.splitlines()[:8]:
        line = line.strip()
        if not line or line.startswith(b"#"):
            continue
        return line.split(b" ", 1)[0] in KEYWORDS[:2]
    return False


def _header(data: bytes) -> tuple[MetaData, int]:
    """The parsed header and the offset where the data starts."""
    end = data.find(b"\nDATA", 0, MAX_HEADER_BYTES)
    if end < 0:
        raise PointCloudError("malformed", f"the PCD header has no DATA line in its first {MAX_HEADER_BYTES} bytes")
    line_end = data.find(b"\n", end + 1)
    if line_end < 0:
        line_end = len(data)
    try:
        lines = [ln.strip() for ln in data[:line_end].decode("ascii").splitlines()]
    except UnicodeDecodeError:
        raise PointCloudError("malformed", "the PCD header is not ASCII text") from None
    lines = [ln for ln in lines if ln and not ln.startswith("#")]
    if len(lines) > MAX_HEADER_LINES:
        raise PointCloudError("malformed", f"the PCD header has {len(lines)} lines; a PCD header has about ten")
    try:
        meta = MetaData.parse_header(lines)
    except (ValidationError, ValueError, TypeError) as exc:
        first = exc.errors()[0] if isinstance(exc, ValidationError) else None
        where = f" ({'.'.join(map(str, first['loc']))}: {first['msg']})" if first else ""
        raise PointCloudError(
            "malformed", f"the PCD header is invalid{where}: it needs FIELDS, SIZE, TYPE, COUNT, WIDTH, POINTS and DATA"
        ) from None
    if not (len(meta.fields) == len(meta.size) == len(meta.type) == len(meta.count)):
        raise PointCloudError("malformed", "the PCD header's FIELDS, SIZE, TYPE and COUNT lines list different numbers of fields")
    return meta, line_end + 1


def _check_sizes(meta: MetaData, data: bytes, start: int, max_points: int) -> None:
    """Declared sizes against the upload and the limit, before pypcd4 allocates anything."""
    if meta.points > max_points:
        raise PointCloudError("too_many_points", f"the PCD header declares {meta.points} points; the limit is {max_points}")
    if meta.points != meta.width * meta.height:
        raise PointCloudError("malformed", f"the PCD header says POINTS {meta.points} but WIDTH x HEIGHT is {meta.width * meta.height}")
    itemsize = int(sum(s * c for s, c in zip(meta.size, meta.count)))
    body = len(data) - start
    if meta.data == "binary" and body < meta.points * itemsize:
        raise PointCloudError(
            "malformed", f"the PCD data is truncated: {meta.points} points need {meta.points * itemsize} bytes, got {body}"
        )
    if meta.data == "binary_compressed" and meta.points:
        if body < 8:
            raise PointCloudError("malformed", "the compressed PCD data is truncated before its size fields")
        compressed, uncompressed = struct.unpack("<II", data[start : start + 8])
        if uncompressed != meta.points * itemsize:
            raise PointCloudError(
                "malformed", f"the compressed PCD block claims {uncompressed} bytes but {meta.points} points need {meta.points * itemsize}"
            )
        if compressed > body - 8:
            raise PointCloudError("malformed", f"the compressed PCD block is truncated: {compressed} bytes declared, {body - 8} present")
    if meta.data == "ascii" and data.count(b"\n", start) + 1 < meta.points:
        raise PointCloudError("malformed", f"the PCD header declares {meta.points} points but the ASCII data has fewer lines")


def read_pcd(data: bytes, max_points: int) -> PcdPoints:
    """x y z and optional labels of a PCD upload; NaN points dropped and counted."""
    meta, start = _header(data)
    missing = [axis for axis in "xyz" if axis not in meta.fields]
    if missing:
        raise PointCloudError("invalid_points", f"the PCD file has no {', '.join(missing)} field (fields: {' '.join(meta.fields)})")
    _check_sizes(meta, data, start, max_points)
    try:
        cloud = PcdCloud.from_fileobj(io.BytesIO(data))
        xyz = cloud.numpy(("x", "y", "z")).astype(np.float64)
        label_field = next((f for f in LABEL_FIELDS if f in meta.fields), None)
        labels = cloud.numpy((label_field,))[:, 0].astype(np.float64) if label_field else None
    except PointCloudError:
        raise
    except Exception as exc:  # noqa: BLE001  (pypcd4, numpy and lzf raise many types for bad data)
        raise PointCloudError("malformed", f"the PCD data cannot be read ({type(exc).__name__}): check the file is complete") from None
    if len(xyz) != meta.points:
        raise PointCloudError("malformed", f"the PCD header declares {meta.points} points but the data holds {len(xyz)}")
    keep = np.isfinite(xyz).all(axis=1)
    dropped = int((~keep).sum())
    if dropped:
        xyz = xyz[keep]
        labels = labels[keep] if labels is not None else None
    if labels is not None and not np.all(np.isfinite(labels) & (labels == np.round(labels))):
        raise PointCloudError("invalid_labels", f"the PCD {label_field} field must hold whole numbers (0/1 or part ids)")
    return PcdPoints(points=xyz, labels=None if labels is None else labels.astype(np.int64), dropped_nan=dropped)
