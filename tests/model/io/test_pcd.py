"""PCD uploads in all three encodings, written here by hand after PCL's specification (not by
pypcd4, the reader), plus organised clouds with NaN pixels and hostile headers."""

import struct
import tracemalloc

import lzf
import numpy as np
import pytest

from model.io.errors import PointCloudError
from model.io.pointcloud import detect_format, read_point_cloud

FIELDS = ("x", "y", "z", "intensity", "label")
TYPES = {"x": ("F", 4), "y": ("F", 4), "z": ("F", 4), "intensity": ("F", 4), "label": ("U", 4)}


def pcd(points, labels, encoding, width=None, height=1, header_overrides=None, comment=True):
    """A PCD file as PCL writes it: a header, then rows (ascii, binary) or columns (compressed)."""
    n = len(points)
    width = n if width is None else width
    intensity = np.linspace(0, 1, n, dtype=np.float32)
    header = {
        "VERSION": "0.7",
        "FIELDS": " ".join(FIELDS),
        "SIZE": " ".join(str(TYPES[f][1]) for f in FIELDS),
        "TYPE": " ".join(TYPES[f][0] for f in FIELDS),
        "COUNT": " ".join("1" for _ in FIELDS),
        "WIDTH": str(width),
        "HEIGHT": str(height),
        "VIEWPOINT": "0 0 0 1 0 0 0",
        "POINTS": str(n),
        "DATA": encoding,
    } | (header_overrides or {})
    text = ("# .PCD v0.7 - Point Cloud Data file format\n" if comment else "") + "".join(f"{k} {v}\n" for k, v in header.items())
    columns = [points[:, 0].astype("<f4"), points[:, 1].astype("<f4"), points[:, 2].astype("<f4"), intensity, labels.astype("<u4")]
    if encoding == "ascii":
        body = "".join(f"{x:.7g} {y:.7g} {z:.7g} {i:.4g} {int(lab)}\n" for x, y, z, i, lab in zip(*columns)).encode()
    elif encoding == "binary":
        rows = np.rec.fromarrays(columns, names=FIELDS)
        body = rows.tobytes()
    else:
        raw = b"".join(c.tobytes() for c in columns)
        packed = lzf.compress(raw)
        body = struct.pack("<II", len(packed), len(raw)) + packed
    return text.encode() + body


@pytest.fixture
def cloud(rng):
    points = rng.normal(size=(300, 3)).astype(np.float32)
    return points, (points[:, 2] > 0).astype(np.uint32)


@pytest.mark.parametrize("encoding", ["ascii", "binary", "binary_compressed"])
def test_each_encoding_gives_the_points_and_the_label_field(cloud, encoding):
    points, labels = cloud
    data = pcd(points, labels, encoding)
    assert detect_format(data, "scan.bin") == "pcd"  # from the content, not the name
    read = read_point_cloud(data, "scan.pcd")
    assert read.format == "pcd" and read.warnings == ()
    assert np.allclose(read.points, points, atol=1e-5) and np.array_equal(read.labels, labels)


def test_a_header_without_the_comment_line_is_still_pcd(cloud):
    assert read_point_cloud(pcd(*cloud, "binary", comment=False)).format == "pcd"


def test_an_organised_cloud_drops_its_nan_pixels_and_says_how_many(cloud):
    points, labels = cloud
    points = points.copy()
    points[::7] = np.nan
    read = read_point_cloud(pcd(points, labels, "binary", width=30, height=10))
    kept = np.isfinite(points).all(axis=1)
    assert len(read.points) == kept.sum() and np.array_equal(read.labels, labels[kept])
    assert read.warnings == (
        f"dropped {(~kept).sum()} NaN point(s) of the PCD (pixels without a return); labels are for the other {kept.sum()}",
    )


def _err(data, kind, match=None, max_points=500_000):
    with pytest.raises(PointCloudError) as info:
        read_point_cloud(data, "x.pcd", max_points=max_points)
    assert info.value.kind == kind, info.value.message
    if match:
        assert match in info.value.message
    return info.value


def test_a_header_declaring_a_billion_points_is_refused_before_any_allocation(cloud):
    data = pcd(*cloud, "binary", width=10**9, header_overrides={"POINTS": str(10**9)})
    tracemalloc.start()
    try:
        _err(data, "too_many_points", "declares 1000000000 points")
        assert tracemalloc.get_traced_memory()[1] < 5 * 2**20
    finally:
        tracemalloc.stop()


def test_a_compressed_block_that_lies_about_its_size_is_refused_before_decompressing(cloud):
    points, labels = cloud
    data = pcd(points, labels, "binary_compressed")
    start = data.index(b"DATA binary_compressed\n") + len(b"DATA binary_compressed\n")
    compressed = struct.unpack("<I", data[start : start + 4])[0]
    bomb = data[:start] + struct.pack("<II", compressed, 2**31) + data[start + 8 :]
    _err(bomb, "malformed", "claims 2147483648 bytes")
    over = data[:start] + struct.pack("<II", compressed + 10**6, 300 * 20) + data[start + 8 :]
    _err(over, "malformed", "truncated")


@pytest.mark.parametrize(
    ("edit", "kind", "match"),
    [
        (lambda d: d[: len(d) - 100], "malformed", "truncated"),  # binary data cut short
        (lambda d: d.replace(b"POINTS 300", b"POINTS 299"), "malformed", "WIDTH x HEIGHT"),
        (lambda d: d.replace(b"FIELDS x y z", b"FIELDS a b c"), "invalid_points", "no x, y, z field"),
        (lambda d: d.replace(b"SIZE 4 4 4 4 4", b"SIZE 4 4 4"), "malformed", "different numbers of fields"),
        (lambda d: d.replace(b"DATA binary", b"DATA lzma"), "malformed", "header is invalid"),
        (lambda d: d.replace(b"\nDATA binary\n", b"\n"), "malformed", "no DATA line"),
        (lambda d: d.replace(b"WIDTH 300", b"WIDTH -3"), "malformed", "header is invalid"),
        (lambda d: d.replace(b"VERSION 0.7", "VERSION 0.7 \u00e9".encode()), "malformed", "not ASCII"),
    ],
)
def test_hostile_headers_and_bodies_get_a_typed_error(cloud, edit, kind, match):
    _err(edit(pcd(*cloud, "binary")), kind, match)


def test_ascii_with_fewer_rows_than_declared_and_bad_tokens(cloud):
    points, labels = cloud
    data = pcd(points, labels, "ascii")
    _err(data[: data.index(b"DATA ascii\n") + 200], "malformed", "fewer lines")
    body = data.index(b"DATA ascii\n") + len(b"DATA ascii\n")
    _err(data[:body] + data[body:].replace(b"\n", b" x\n", 5), "malformed", "cannot be read")


def test_labels_that_are_not_whole_numbers_are_refused(cloud):
    points, _ = cloud
    data = pcd(points, np.zeros(len(points)), "binary").replace(b"TYPE F F F F U", b"TYPE F F F F F")
    body = data.index(b"DATA binary\n") + len(b"DATA binary\n")
    rows = np.frombuffer(data[body:], dtype=[(f, "<f4") for f in FIELDS]).copy()
    rows["label"] = 0.5
    _err(data[:body] + rows.tobytes(), "invalid_labels")
