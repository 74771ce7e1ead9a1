"""The reader: every format round-trips, every malformed case raises the one typed error."""

import io
import zipfile

import numpy as np
import pytest

from model.io.errors import PointCloudError
from model.io.pointcloud import detect_format, read_labels, read_point_cloud, write_npy, write_ply


@pytest.fixture
def cloud(rng):
    return rng.normal(size=(300, 3)).astype(np.float32), rng.integers(0, 2, 300)


def _ply(points, labels=None, fmt="binary_little_endian", dtype="float", label_name="label", faces=False):
    endian = {"binary_little_endian": "<", "binary_big_endian": ">"}.get(fmt)
    code = {"float": "f4", "double": "f8"}[dtype]
    header = ["ply", f"format {fmt} 1.0", "comment test", f"element vertex {len(points)}"]
    header += [f"property {dtype} {a}" for a in "xyz"]
    fields = [(a, (endian or "<") + code) for a in "xyz"]
    if labels is not None:
        header.append(f"property uchar {label_name}")
        fields.append((label_name, "u1"))
    if faces:
        header += ["element face 1", "property list uchar int vertex_indices"]
    header.append("end_header")
    head = ("\n".join(header) + "\n").encode()
    table = np.empty(len(points), dtype=fields)
    for i, a in enumerate("xyz"):
        table[a] = points[:, i]
    if labels is not None:
        table[label_name] = labels
    if fmt == "ascii":
        rows = [" ".join(str(v) for v in row) for row in table.tolist()]
        body = ("\n".join(rows) + "\n").encode()
        if faces:
            body += b"3 0 1 2\n"
        return head + body
    body = table.tobytes()
    if faces:
        body += np.array([3], "u1").tobytes() + np.array([0, 1, 2], (endian or "<") + "i4").tobytes()
    return head + body


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
@pytest.mark.parametrize("dtype", ["float", "double"])
def test_ply_round_trip(cloud, fmt, dtype):
    pts, lab = cloud
    out = read_point_cloud(_ply(pts, lab, fmt, dtype, faces=True), "a.ply")
    assert out.format == "ply" and np.allclose(out.points, pts, atol=1e-6)
    assert np.array_equal(out.labels, lab)


def test_ply_graspable_property_and_no_labels(cloud):
    pts, lab = cloud
    assert np.array_equal(read_point_cloud(_ply(pts, lab, label_name="graspable")).labels, lab)
    assert read_point_cloud(_ply(pts)).labels is None


def test_writers_round_trip(cloud):
    pts, lab = cloud
    for data in (write_ply(pts, lab), write_ply(pts, lab, binary=False)):
        out = read_point_cloud(data)
        assert np.allclose(out.points, pts, atol=1e-6) and np.array_equal(out.labels, lab)
    out = read_point_cloud(write_npy(pts, lab), "x.npy")
    assert out.format == "npy" and np.array_equal(out.labels, lab)
    assert read_point_cloud(write_npy(pts)).labels is None


def test_npz_and_text(cloud):
    pts, lab = cloud
    buf = io.BytesIO()
    np.savez_compressed(buf, points=pts, labels=lab)
    out = read_point_cloud(buf.getvalue())
    assert out.format == "npz" and np.array_equal(out.labels, lab)
    text = "\n".join(f"{x} {y} {z} 0 0 1 {g}" for (x, y, z), g in zip(pts.tolist(), lab)).encode()
    out = read_point_cloud(b"# a comment\n" + text)
    assert out.format == "text" and np.allclose(out.points, pts, atol=1e-5) and np.array_equal(out.labels, lab)
    out = read_point_cloud("\n".join(f"{x} {y} {z}" for x, y, z in pts.tolist()).encode())
    assert out.labels is None


def test_npy_big_endian_and_fortran(cloud):
    pts, _ = cloud
    for arr in (pts.astype(">f8"), np.asfortranarray(pts)):
        buf = io.BytesIO()
        np.save(buf, arr)
        assert np.allclose(read_point_cloud(buf.getvalue()).points, pts)


def _npy(arr, **kw):
    buf = io.BytesIO()
    np.save(buf, arr, **kw)
    return buf.getvalue()


def _err(data, kind, name=None, **kw):
    with pytest.raises(PointCloudError) as info:
        read_point_cloud(data, name, **kw)
    assert info.value.kind == kind, info.value.message
    assert len(info.value.message) > 10
    return info.value


def test_malformed_inputs(cloud):
    pts, lab = cloud
    good = _ply(pts, lab)
    _err(b"", "malformed")
    _err(np.random.default_rng(1).bytes(4096), "unsupported_format", "x.bin")
    _err(good[: len(good) - 100], "malformed")  # truncated binary body
    lying = good.replace(b"element vertex 300", b"element vertex 1000000000")
    e = _err(lying, "too_many_points")
    assert "1000000000" in e.message
    e = _err(lying, "malformed", max_points=10**10)
    assert "bytes" in e.message
    _err(_ply(pts, lab, "ascii").replace(b"element vertex 300", b"element vertex 400"), "malformed")
    _err(good.replace(b"property float x", b"property float128 x"), "malformed")
    _err(good.replace(b"binary_little_endian", b"binary_middle_endian"), "malformed")
    _err(b"ply\nformat ascii 1.0\n" + b"comment x\n" * 200_000 + b"element vertex 1\n", "malformed")
    _err(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n", "invalid_points")


def test_bad_values(cloud):
    pts, _ = cloud
    bad = pts.copy()
    bad[5, 1] = np.nan
    assert "index 5" in _err(write_npy(bad), "invalid_points").message
    bad[5, 1] = np.inf
    _err(write_ply(bad), "invalid_points")
    _err(b"1 2 3\n4 5\n", "malformed")
    _err(b"1 2 3 4 5\n", "malformed")


def test_npy_hostile(cloud):
    pts, _ = cloud
    _err(_npy(np.array([{"a": 1}], dtype=object), allow_pickle=True), "invalid_points")
    _err(_npy(pts[:, 0]), "invalid_points")  # 1-D
    _err(_npy(np.zeros((2, 2, 2, 2, 3))), "invalid_points")
    _err(_npy(pts.astype(np.complex64)), "invalid_points")
    _err(_npy(np.zeros((10, 5))), "invalid_points")
    huge = _npy(np.zeros((10, 3))).replace(b"(10, 3)", b"(400000, 3)")
    _err(huge, "malformed")
    _err(_npy(np.zeros((10, 3))).replace(b"(10, 3)", b"(10000000000, 3)"), "too_many_points")


def test_zip_bomb_is_capped():
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("points.npy", _npy(np.zeros((1000, 3))) + b"\0" * (50 * 1024 * 1024))
    _err(buf.getvalue(), "too_many_points", max_points=1000)
    _err(b"PK\x03\x04" + b"\0" * 100, "malformed")


def test_labels_files():
    assert read_labels(b"0\n1\n1\n").tolist() == [0, 1, 1]
    assert read_labels(_npy(np.array([[1], [0]]))).tolist() == [1, 0]
    with pytest.raises(PointCloudError):
        read_labels(b"0.5\n1\n")
    with pytest.raises(PointCloudError):
        read_labels(b"\x00\xff")
    with pytest.raises(PointCloudError) as info:
        read_labels(_npy(np.array([{"a": 1}], dtype=object), allow_pickle=True))
    assert info.value.kind == "invalid_labels"


def test_detect_format_uses_content_not_name(cloud):
    pts, lab = cloud
    assert detect_format(write_ply(pts, lab), "cloud.npy") == "ply"
    assert detect_format(write_npy(pts), "cloud.ply") == "npy"


@pytest.mark.parametrize("binary", [True, False])
def test_a_ply_written_with_faces_reads_back_as_the_same_labelled_mesh(binary):
    import trimesh

    from model.io.mesh import mesh_format, read_mesh

    box = trimesh.creation.box()
    labels = (box.vertices[:, 2] > 0).astype(np.uint8)
    data = write_ply(box.vertices, labels, binary=binary, faces=box.faces)
    assert mesh_format(data) == "ply"
    mesh = read_mesh(data, "ply", 1000)
    assert np.allclose(mesh.vertices, box.vertices, atol=1e-6) and np.array_equal(mesh.faces, box.faces)
    assert np.array_equal(read_point_cloud(data, "a.ply").labels, labels)
