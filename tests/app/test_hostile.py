"""Hostile uploads, generated here: each gets its documented 4xx (or a right answer), the server
stays ready, and refusing each upload takes a bounded amount of memory (traced by tracemalloc)."""

import io
import tracemalloc
import zipfile

import numpy as np
import pytest

from model.io.pointcloud import write_npy, write_ply
from tests.conftest import EXAMPLES

# Python and numpy memory one hostile upload may take while it is refused: six times the test
# server's 8 MiB upload limit (the measured worst is the ZIP bomb, decompressed only up to the
# point limit, about 31 MB; a reader that inflated it whole would take gigabytes)
PEAK_ALLOCATED_LIMIT_MB = 48
RNG = np.random.default_rng(0)
CLOUD = RNG.normal(size=(500, 3)).astype(np.float32)


def _npy(arr, **kw) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr, **kw)
    return buf.getvalue()


def _ply_header(count: int, body: bytes = b"", prop: str = "float", comments: int = 0) -> bytes:
    head = "ply\nformat binary_little_endian 1.0\n" + "comment x\n" * comments
    head += f"element vertex {count}\n" + "".join(f"property {prop} {a}\n" for a in "xyz") + "end_header\n"
    return head.encode() + body


def _zip_bomb() -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("points.npy", _npy(np.zeros((10, 3))) + b"\0" * (64 * 1024 * 1024))
    return buf.getvalue()


HOSTILE = {
    "empty": (b"", 400),
    "random bytes": (bytes(RNG.integers(128, 256, 4096, dtype=np.uint8)), 415),
    "1e9 vertices declared": (_ply_header(10**9, b"\0" * 24), 413),
    "lying count (more than present)": (_ply_header(400_000, CLOUD.tobytes()), 400),
    "truncated binary body": (write_ply(CLOUD)[:-7], 400),
    "unsupported property type": (_ply_header(500, CLOUD.tobytes(), prop="float128"), 400),
    "a million comment lines": (_ply_header(500, CLOUD.tobytes(), comments=1_000_000), 413),
    "header over 1 MiB": (_ply_header(500, CLOUD.tobytes(), comments=150_000), 400),
    "NaN": (write_npy(np.where(np.arange(1500).reshape(500, 3) == 7, np.nan, CLOUD)), 422),
    "Inf": (write_npy(np.where(np.arange(1500).reshape(500, 3) == 9, np.inf, CLOUD)), 422),
    "all points identical": (write_npy(np.ones((500, 3))), 422),
    "fewer than the minimum": (write_npy(CLOUD[:10]), 422),
    "more than the maximum": (_npy(np.zeros((10, 3))).replace(b"(10, 3)", b"(600000, 3)"), 413),
    "NPY object dtype": (_npy(np.array([{"x": 1}] * 3, dtype=object), allow_pickle=True), 422),
    "NPY 1-D": (_npy(CLOUD[:, 0]), 422),
    "NPY 5-D": (_npy(np.zeros((4, 4, 4, 4, 3))), 422),
    "NPY complex": (_npy(CLOUD.astype(np.complex64)), 422),
    "NPY huge shape claimed": (_npy(np.zeros((10, 3))).replace(b"(10, 3)", b"(400000, 3)"), 400),
    "ZIP bomb as NPZ": (_zip_bomb(), 413),
}
VALID_ODDITIES = {
    "NPY Fortran order": _npy(np.asfortranarray(CLOUD)),
    "NPY big-endian": _npy(CLOUD.astype(">f8")),
    "collinear": write_npy(np.c_[np.linspace(0, 1, 300), np.zeros(300), np.zeros(300)]),
    "planar": write_npy(np.c_[RNG.random((300, 2)), np.zeros(300)]),
}


def _post(client, data, class_id="mug", labels=None):
    files = {"file": ("upload.bin", data)}
    if labels is not None:
        files["labels"] = ("labels.txt", labels)
    return client.post("/segment", data={"class_id": class_id}, files=files)


@pytest.mark.parametrize("name", list(HOSTILE))
def test_hostile_file(client, name):
    data, status = HOSTILE[name]
    tracemalloc.start()
    try:
        r = _post(client, data)
        peak_mb = tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()
    assert peak_mb < PEAK_ALLOCATED_LIMIT_MB, f"{name}: {peak_mb:.0f} MB allocated to refuse it"
    assert r.status_code == status, (name, r.text[:300])
    body = r.json()
    assert set(body) == {"error", "detail"} and len(body["detail"]) > 15
    assert client.get("/readyz").status_code == 200


@pytest.mark.parametrize("name", list(VALID_ODDITIES))
def test_odd_but_valid_files_get_labels(client, name):
    r = _post(client, VALID_ODDITIES[name], class_id=3)
    assert r.status_code == 200, r.text[:300]
    assert len(r.json()["labels"]) == r.json()["num_points"]


@pytest.mark.parametrize("labels", [b"0\n1\n", ("\n".join(["3"] * 2048)).encode(), ("\n".join(["-1"] * 2048)).encode()])
def test_hostile_labels(client, labels):
    r = _post(client, (EXAMPLES / "knife.npy").read_bytes(), class_id=3, labels=labels)
    assert r.status_code == 422 and r.json()["error"] == "invalid_labels"


@pytest.mark.parametrize("class_id", ["-1", "6", "1e9", "1000000000", "../../etc", "%00", "mug; rm -rf /"])
def test_hostile_class_ids(client, class_id):
    r = _post(client, (EXAMPLES / "mug.ply").read_bytes(), class_id=class_id)
    assert r.status_code == 422 and r.json()["error"] == "invalid_class"
