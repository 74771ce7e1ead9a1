"""The reader's limits and refusals that the hostile-upload suite does not reach, one by one."""

import io
import zipfile

import numpy as np
import pytest

from model.io.errors import PointCloudError
from model.io.pointcloud import read_point_cloud


def refused(data: bytes, kind: str, match: str, filename: str | None = None, max_points: int = 500_000) -> None:
    with pytest.raises(PointCloudError, match=match) as caught:
        read_point_cloud(data, filename, max_points=max_points)
    assert caught.value.kind == kind


def npy(arr: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr)
    return buf.getvalue()


def npz(**arrays: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def test_text_over_the_point_limit_is_refused():
    text = "\n".join("0.1 0.2 0.3" for _ in range(101)).encode()
    refused(text, "too_many_points", "over the limit of 100", max_points=100)
    assert len(read_point_cloud(text, max_points=101).points) == 101


def test_an_npy_header_over_its_size_cap_is_refused():
    """numpy's header parser is capped at 10,000 bytes: a header padded past it is unreadable."""
    body = np.zeros((4, 3), np.float32).tobytes()
    header = "{'descr': '<f4', 'fortran_order': False, 'shape': (4, 3), }" + " " * 20_000 + "\n"
    data = b"\x93NUMPY\x02\x00" + len(header).to_bytes(4, "little") + header.encode() + body
    refused(data, "malformed", "unreadable header")


def test_coordinates_that_overflow_float32_are_refused():
    refused(npy(np.array([[1e39, 0, 0]] * 100, dtype=np.float64)), "invalid_points", "overflow 32-bit floats")


def test_an_npz_without_points_names_what_it_has():
    refused(npz(xyz=np.zeros((100, 3), np.float32)), "invalid_points", r"needs a 'points' array; it has \['xyz'\]")


def test_an_npz_whose_label_count_differs_is_refused():
    data = npz(points=np.zeros((100, 3), np.float32), labels=np.zeros(99, np.uint8))
    refused(data, "invalid_labels", "100 points but 99 labels")


def test_a_negative_ply_count_is_refused():
    data = b"ply\nformat ascii 1.0\nelement vertex -5\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
    refused(data, "malformed", "negative count")


def test_list_properties_on_ply_vertices_are_refused():
    data = (
        b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
        b"property list uchar int tags\nend_header\n0 0 0 1 5\n1 1 1 1 6\n"
    )
    refused(data, "malformed", "list properties on PLY vertices")


def test_a_zip_that_is_not_an_npz_is_damaged_or_unreadable():
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("points.npy", b"not an array")
    refused(buf.getvalue(), "malformed", "unreadable header")
