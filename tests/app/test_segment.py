import io

import numpy as np
import pytest

from model.geometry.views import MAX_VIEWS
from model.io.pointcloud import read_point_cloud, write_npy, write_ply
from tests.conftest import EXAMPLES


def _post(client, data, name="cloud.ply", class_id="mug", labels=None, params=None, form=None):
    files = {"file": (name, data)}
    if labels is not None:
        files["labels"] = ("labels.txt", labels)
    return client.post("/segment", data={"class_id": class_id, **(form or {})}, files=files, params=params or {})


def test_ply_with_labels_gives_iou(client):
    data = (EXAMPLES / "mug.ply").read_bytes()
    r = _post(client, data)
    assert r.status_code == 200, r.text
    body = r.json()
    n = len(read_point_cloud(data).points)
    assert body["num_points"] == n and len(body["labels"]) == n and len(body["graspable_probability"]) == n
    assert set(body["labels"]) <= {0, 1} and body["class_name"] == "mug" and body["class_id"] == 4
    assert set(body["iou"]) == {"graspable", "non_graspable", "mean"}
    assert 0 <= body["iou"]["mean"] <= 1
    assert body["graspable_fraction"] == pytest.approx(np.mean(body["labels"]))
    assert set(body["timings_ms"]) == {"parse", "mesh", "model", "regions", "total"}
    assert body["model"]["name"] == "graspseg-enhanced-dgcnn"


def test_npy_without_labels_and_separate_label_file(client):
    data = (EXAMPLES / "knife.npy").read_bytes()
    r = _post(client, data, "knife.npy", class_id="3")
    assert r.status_code == 200 and r.json()["iou"] is None
    labels = (EXAMPLES / "knife_labels.txt").read_bytes()
    r = _post(client, data, "knife.npy", class_id="KNIFE", labels=labels)
    assert r.status_code == 200 and r.json()["iou"] is not None
    part_ids = "\n".join(str(6 + int(v)) for v in labels.split()).encode()  # knife parts 6/7
    assert _post(client, data, "knife.npy", class_id=3, labels=part_ids).json()["iou"] == r.json()["iou"]


@pytest.mark.parametrize("n", [100, 200_000])
def test_resampling_returns_a_label_per_point(client, rng, n):
    pts = rng.normal(size=(n, 3)).astype(np.float32)
    r = _post(client, write_npy(pts), "c.npy", class_id=0)
    assert r.status_code == 200 and len(r.json()["labels"]) == n


def test_unknown_pose_gives_the_same_labels_in_any_pose_and_says_where_up_is(client):
    from scipy.spatial.transform import Rotation

    pts = read_point_cloud((EXAMPLES / "mug.ply").read_bytes()).points
    upright = _post(client, write_npy(pts), "m.npy").json()
    assert upright["orientation"] == "up" and upright["up"] == [0.0, 0.0, 1.0]
    turn = Rotation.random(random_state=7).as_matrix().astype(np.float32)
    a = _post(client, write_npy(pts), "m.npy", form={"orientation": "any"}).json()
    b = _post(client, write_npy(pts @ turn.T), "m.npy", form={"orientation": "any"}).json()
    assert a["orientation"] == "any" and np.linalg.norm(a["up"]) == pytest.approx(1.0, abs=1e-3)
    assert np.allclose(b["up"], turn @ np.array(a["up"]), atol=1e-3)  # the up found turns with the cloud
    assert np.mean(np.array(a["labels"]) == np.array(b["labels"])) > 0.99
    r = _post(client, write_npy(pts), "m.npy", form={"orientation": "sideways"})
    assert r.status_code == 422


def test_views_are_averaged_on_request_and_bounded(client):
    data = (EXAMPLES / "knife.npy").read_bytes()
    one = _post(client, data, "knife.npy", class_id=3).json()
    four = _post(client, data, "knife.npy", class_id=3, form={"views": "4"}).json()
    assert one["views"] == 1 and four["views"] == 4
    assert len(four["labels"]) == len(one["labels"]) and four["graspable_probability"] != one["graspable_probability"]
    for bad in ("0", str(MAX_VIEWS + 1), "two"):
        r = _post(client, data, "knife.npy", class_id=3, form={"views": bad})
        assert r.status_code == 422 and r.json()["error"] == "invalid_request" and "views" in r.json()["detail"], bad


def test_same_upload_same_answer(client, rng):
    pts = rng.normal(size=(5000, 3)).astype(np.float32) * 0.05
    a = _post(client, write_npy(pts), "c.npy", class_id=1).json()
    b = _post(client, write_npy(pts), "c.npy", class_id=1).json()
    assert a["labels"] == b["labels"] and a["graspable_probability"] == b["graspable_probability"]


def test_ply_output_keeps_coordinates_and_colours(client):
    data = (EXAMPLES / "mug.ply").read_bytes()
    r = _post(client, data, params={"format": "ply"})
    assert r.status_code == 200 and r.content.startswith(b"ply\n")
    back = read_point_cloud(r.content)
    assert np.allclose(back.points, read_point_cloud(data).points)
    assert b"property uchar red" in r.content[:400]
    assert back.labels.tolist() == _post(client, data).json()["labels"]


def test_degenerate_cloud_falls_back_and_says_so(client):
    pts = np.c_[np.linspace(0, 1, 200), np.zeros(200), np.zeros(200)]
    body = _post(client, write_npy(pts), "line.npy", class_id=3).json()
    assert len(body["labels"]) == 200
    assert body["neighbourhood"] in ("mesh", "knn")
    if body["neighbourhood"] == "knn":
        assert body["warnings"]


BAD = [
    ("empty", b"", "cloud.ply", 400, "unreadable_file"),
    ("random", bytes(np.random.default_rng(0).integers(128, 256, 3000, dtype=np.uint8)), "x.bin", 415, "unsupported_format"),
    ("truncated", write_ply(np.zeros((500, 3)) + np.arange(500)[:, None])[:-50], "t.ply", 400, "unreadable_file"),
    ("nan", write_npy(np.full((100, 3), np.nan)), "n.npy", 422, "invalid_points"),
    ("few", write_npy(np.random.default_rng(0).normal(size=(10, 3))), "f.npy", 422, "invalid_points"),
    ("shape", write_npy(np.zeros((100, 4, 2)).reshape(100, 8)), "s.npy", 422, "invalid_points"),
]


@pytest.mark.parametrize("name,data,filename,status,code", BAD, ids=[b[0] for b in BAD])
def test_bad_files(client, name, data, filename, status, code):
    r = _post(client, data, filename)
    assert r.status_code == status, r.text
    assert r.json()["error"] == code and len(r.json()["detail"]) > 15
    assert client.get("/readyz").status_code == 200


@pytest.mark.parametrize("class_id", ["-1", "6", "1e9", "../../etc", "cup", ""])
def test_bad_class(client, class_id):
    r = _post(client, (EXAMPLES / "mug.ply").read_bytes(), class_id=class_id)
    assert r.status_code == 422 and r.json()["error"] in ("invalid_class", "invalid_request")


def test_bad_labels(client):
    data = (EXAMPLES / "knife.npy").read_bytes()
    r = _post(client, data, "knife.npy", class_id=3, labels=b"0\n1\n")
    assert r.status_code == 422 and r.json()["error"] == "invalid_labels" and "labels" in r.json()["detail"]
    r = _post(client, data, "knife.npy", class_id=3, labels=("\n".join(["5"] * 2048)).encode())
    assert r.status_code == 422 and r.json()["error"] == "invalid_labels"


def test_missing_fields(client):
    r = client.post("/segment", data={"class_id": "mug"})
    assert r.status_code == 422 and r.json()["error"] == "invalid_request" and "file" in r.json()["detail"]


def test_too_many_points(client, settings):
    big = io.BytesIO()
    np.save(big, np.zeros((10, 3), np.float32))
    header_lie = big.getvalue().replace(b"(10, 3)", b"(900000, 3)")
    r = _post(client, header_lie, "big.npy")
    assert r.status_code == 413 and r.json()["error"] == "too_many_points"


def test_upload_limit_while_streaming(client, settings):
    chunk = b"0 0 0\n" * 100_000

    def body():
        for _ in range(20):  # 12 MB, over the 8 MiB test limit; no Content-Length is sent
            yield chunk

    boundary = "graspsegboundary"
    head = (
        f'--{boundary}\r\nContent-Disposition: form-data; name="class_id"\r\n\r\nmug\r\n'
        f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="big.txt"\r\n\r\n'
    ).encode()

    def stream():
        yield head
        yield from body()
        yield f"\r\n--{boundary}--\r\n".encode()

    r = client.post("/segment", content=stream(), headers={"content-type": f"multipart/form-data; boundary={boundary}"})
    assert r.status_code == 413 and r.json()["error"] == "payload_too_large"
    r = client.post(
        "/segment", content=b"x" * 10, headers={"content-length": str(10**10), "content-type": "multipart/form-data; boundary=x"}
    )
    assert r.status_code == 413
    assert client.get("/readyz").status_code == 200


def test_micro_batched_service_answers_like_the_default(client, settings):
    """Concurrent requests through the micro-batcher get the labels the default service gives."""
    from concurrent.futures import ThreadPoolExecutor

    from fastapi.testclient import TestClient

    from app.main import create_app

    data = (EXAMPLES / "mug.ply").read_bytes()
    expected = _post(client, data).json()["labels"]
    # a 300 ms window: four requests in flight at once reach the batcher within it
    batched = settings.model_copy(update={"max_concurrency": 4, "batch_max": 4, "batch_wait_ms": 300.0})
    with TestClient(create_app(batched)) as c:
        batcher = c.app.state.service.segmenter.forward
        before = (batcher.batches_run, batcher.clouds_run)  # the warm-up's lone clouds
        with ThreadPoolExecutor(4) as pool:
            answers = list(pool.map(lambda _: _post(c, data), range(8)))
        batches, clouds = batcher.batches_run - before[0], batcher.clouds_run - before[1]
        assert all(r.status_code == 200 for r in answers)
        assert all(r.json()["labels"] == expected for r in answers)  # the same labels as one at a time
        assert clouds == 8 and batches < clouds, (batches, clouds)  # at least one forward joined two or more clouds


def test_the_answer_names_the_smoothing_the_card_serves(client, settings, random_weights, tmp_path):
    import json
    import shutil

    from fastapi.testclient import TestClient

    from app.main import create_app

    data = (EXAMPLES / "mug.ply").read_bytes()
    assert _post(client, data).json()["smoothing"] is None  # the fixture's card names none
    weights = tmp_path / "smoothed.pt"
    shutil.copy(random_weights, weights)
    card = json.loads(random_weights.with_suffix(".json").read_text())
    card["postprocess"] = {"smoothing": {"k": 10, "blend": 0.5, "rounds": 2}}
    weights.with_suffix(".json").write_text(json.dumps(card))
    with TestClient(create_app(settings.model_copy(update={"weights": weights}))) as c:
        body = _post(c, data).json()
    assert body["smoothing"] == {"k": 10, "blend": 0.5, "rounds": 2}


def test_points_come_back_only_when_asked_in_the_uploads_frame(client):
    data = (EXAMPLES / "mug.ply").read_bytes()
    sent = read_point_cloud(data, "mug.ply").points
    plain = _post(client, data).json()
    assert "points" not in plain  # the answer clients already parse is unchanged
    answer = _post(client, data, params={"include_points": "true"}).json()
    assert np.allclose(answer["points"], sent, atol=1e-6)
    assert answer["labels"] == plain["labels"]


def test_pcd_in_every_encoding_gets_the_same_labels_and_a_hostile_one_a_4xx(client):
    from tests.model.io.test_pcd import pcd

    cloud = read_point_cloud((EXAMPLES / "mug.ply").read_bytes(), "mug.ply")
    answers = [
        _post(client, pcd(cloud.points, cloud.labels.astype(np.uint32), encoding), name="mug.pcd").json()
        for encoding in ("ascii", "binary", "binary_compressed")
    ]
    assert all(a["num_points"] == len(cloud.points) and a["iou"] is not None for a in answers)
    assert answers[0]["labels"] == answers[1]["labels"] == answers[2]["labels"]
    hostile = pcd(cloud.points, cloud.labels.astype(np.uint32), "binary", width=10**9, header_overrides={"POINTS": str(10**9)})
    r = _post(client, hostile, name="mug.pcd")
    assert r.status_code == 413 and r.json()["error"] == "too_many_points"
    assert client.get("/readyz").status_code == 200


def test_large_answers_are_gzipped_for_clients_that_ask_and_small_ones_are_not(client):
    data = (EXAMPLES / "mug.ply").read_bytes()
    files = {"file": ("mug.ply", data)}
    zipped = client.post("/segment", data={"class_id": "mug"}, files=files, headers={"Accept-Encoding": "gzip"})
    plain = client.post("/segment", data={"class_id": "mug"}, files=files, headers={"Accept-Encoding": "identity"})
    assert zipped.headers["content-encoding"] == "gzip" and "content-encoding" not in plain.headers
    same = lambda a: {k: v for k, v in a.json().items() if k != "timings_ms"}  # noqa: E731
    assert same(zipped) == same(plain)  # the client decodes it to the same answer
    assert int(zipped.headers["content-length"]) < len(plain.content) / 3
    probe = client.get("/readyz", headers={"Accept-Encoding": "gzip"})
    assert "content-encoding" not in probe.headers  # under the 4 KB threshold


def test_grasp_regions_come_with_every_answer_and_as_a_ply_property(client):
    data = (EXAMPLES / "mug.ply").read_bytes()
    answer = _post(client, data).json()
    regions = answer["grasp_regions"]
    assert sum(r["point_count"] for r in regions) <= sum(answer["labels"])
    for region in regions:
        assert len(region["centroid"]) == 3 and len(region["axes"]) == 3 and len(region["extents"]) == 3
        assert abs(np.linalg.norm(region["approach"]) - 1) < 1e-4
        assert 0 <= region["mean_probability"] <= 1
    ply = _post(client, data, params={"format": "ply"}).content
    assert b"property short region\n" in ply[:400]
    assert len(read_point_cloud(ply, "answer.ply").points) == answer["num_points"]


def test_a_mesh_in_every_format_gets_vertex_and_face_labels_that_agree(client):
    import trimesh

    from tests.model.io.test_mesh import export

    mesh = trimesh.creation.annulus(r_min=0.03, r_max=0.04, height=0.1, sections=24)
    shares = {}
    for fmt in ("ply", "obj", "stl", "off", "glb"):
        r = _post(client, export(mesh, fmt), name=f"mug.{fmt}")
        assert r.status_code == 200, (fmt, r.text)
        answer = r.json()
        assert len(answer["face_labels"]) == len(mesh.faces) and len(answer["labels"]) == answer["num_points"]
        assert any("labels are per vertex" in w for w in answer["warnings"])
        shares[fmt] = np.mean(answer["face_labels"])
        ply = _post(client, export(mesh, fmt), name=f"mug.{fmt}", params={"format": "ply"}).content
        assert f"element face {len(mesh.faces)}\n".encode() in ply[:600], fmt  # the answer opens as the mesh
    assert max(shares.values()) - min(shares.values()) <= 0.02, shares
    assert "face_labels" not in _post(client, (EXAMPLES / "mug.ply").read_bytes()).json()  # clouds: unchanged
    r = _post(client, export(mesh, "stl")[:80] + (10**9).to_bytes(4, "little") + export(mesh, "stl")[84:], name="mug.stl")
    assert r.status_code == 413 and client.get("/readyz").status_code == 200
