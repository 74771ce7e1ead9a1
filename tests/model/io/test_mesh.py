"""Mesh uploads: every format trimesh writes, read back with its counts; hostile files refused
with a typed error before anything large is allocated."""

import json
import struct
import tracemalloc

import numpy as np
import pytest
import trimesh

from model.io.errors import PointCloudError
from model.io.mesh import mesh_format, read_mesh
from model.io.pointcloud import detect_format

FORMATS = ["ply", "obj", "stl", "off", "glb"]


@pytest.fixture(scope="module")
def mug():
    return trimesh.creation.annulus(r_min=0.03, r_max=0.04, height=0.1, sections=24)


def export(mesh, fmt) -> bytes:
    data = mesh.export(file_type=fmt)
    return data.encode() if isinstance(data, str) else data


@pytest.mark.parametrize("fmt", FORMATS)
def test_each_format_is_recognised_from_its_content_and_read_whole(mug, fmt):
    data = export(mug, fmt)
    assert mesh_format(data, "upload") == fmt
    mesh = read_mesh(data, fmt, max_points=500_000)
    assert len(mesh.faces) == len(mug.faces)
    assert np.isclose(trimesh.Trimesh(mesh.vertices, mesh.faces, process=False).area, mug.area, rtol=1e-5)
    samples, faces = mesh.sample(2048)
    assert samples.shape == (2048, 3) and faces.max() < len(mesh.faces)
    assert np.array_equal(samples, mesh.sample(2048)[0])  # deterministic


def test_a_point_cloud_is_not_taken_for_a_mesh(mug):
    vertices_only = trimesh.PointCloud(mug.vertices).export(file_type="ply")
    assert mesh_format(vertices_only) is None and detect_format(vertices_only) == "ply"
    assert mesh_format(b"0.1 0.2 0.3\n0.4 0.5 0.6\n") is None


def _refused(data, fmt, kind, words, max_points=500_000):
    with pytest.raises(PointCloudError) as info:
        read_mesh(data, fmt, max_points)
    assert info.value.kind == kind and words in info.value.message, info.value.message


def test_a_glb_declaring_a_billion_faces_is_refused_before_it_is_parsed(mug):
    data = export(mug, "glb")
    length = struct.unpack("<I", data[12:16])[0]
    gltf = json.loads(data[20 : 20 + length])
    for accessor in gltf["accessors"]:
        accessor["count"] = 3 * 10**9
    text = json.dumps(gltf).encode()
    text += b" " * ((4 - len(text) % 4) % 4)
    rest = data[20 + length :]
    lying = struct.pack("<4sII", b"glTF", 2, 20 + len(text) + len(rest)) + struct.pack("<II", len(text), 0x4E4F534A) + text + rest
    tracemalloc.start()
    try:
        _refused(lying, "glb", "too_many_points", "declares 3000000000 vertices")
        assert tracemalloc.get_traced_memory()[1] < 5 * 2**20
    finally:
        tracemalloc.stop()


def test_counts_over_the_limit_are_refused_for_every_format(mug):
    for fmt in FORMATS:
        _refused(export(mug, fmt), fmt, "too_many_points", "the limits are", max_points=10)


def test_a_binary_stl_whose_count_lies_and_truncated_files(mug):
    stl = export(mug, "stl")
    lying = stl[:80] + struct.pack("<I", 10**9) + stl[84:]
    assert mesh_format(lying, "part.stl") == "stl"
    _refused(lying, "stl", "too_many_points", "declares")
    short = stl[:80] + struct.pack("<I", 10) + stl[84:]
    _refused(short, "stl", "malformed", "declares 10 triangles")
    _refused(export(mug, "glb")[:-200], "glb", "malformed", "GLB header")
    _refused(export(mug, "ply")[:-500], "ply", "malformed", "cannot be read")


def test_degenerate_and_non_finite_meshes_are_refused(mug):
    flat = trimesh.Trimesh(np.zeros((3, 3)), [[0, 1, 2]], process=False)
    _refused(export(flat, "off"), "off", "invalid_points", "zero area")
    nan = mug.copy()
    nan.vertices[0] = np.nan
    _refused(export(nan, "off"), "off", "invalid_points", "NaN")
    _refused(b"OFF\nnot numbers\n", "off", "malformed", "OFF header")
    _refused(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "obj", "malformed", "")
