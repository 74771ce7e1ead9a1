"""The Open Inference Protocol v2 routes, checked against the protocol's documented request and
response shapes (the KServe / Triton REST specification) and against /segment's answers."""

import jsonschema
import numpy as np
import pytest

from model.io.pointcloud import read_point_cloud
from tests.conftest import EXAMPLES

# The protocol's response objects, as its specification writes them ($string, $number, #optional)
TENSOR = {
    "type": "object",
    "required": ["name", "shape", "datatype", "data"],
    "properties": {
        "name": {"type": "string"},
        "shape": {"type": "array", "items": {"type": "integer"}},
        "datatype": {
            "enum": ["BOOL", "UINT8", "UINT16", "UINT32", "UINT64", "INT8", "INT16", "INT32", "INT64", "FP16", "FP32", "FP64", "BYTES"]
        },
        "parameters": {"type": "object"},
        "data": {"type": "array"},
    },
}
INFERENCE_RESPONSE = {
    "type": "object",
    "required": ["model_name", "outputs"],
    "properties": {
        "model_name": {"type": "string"},
        "model_version": {"type": "string"},
        "id": {"type": "string"},
        "parameters": {"type": "object"},
        "outputs": {"type": "array", "items": TENSOR},
    },
}
METADATA_TENSOR = {"type": "object", "required": ["name", "datatype", "shape"]}
MODEL_METADATA = {
    "type": "object",
    "required": ["name", "platform", "inputs", "outputs"],
    "properties": {
        "name": {"type": "string"},
        "versions": {"type": "array", "items": {"type": "string"}},
        "platform": {"type": "string"},
        "inputs": {"type": "array", "items": METADATA_TENSOR},
        "outputs": {"type": "array", "items": METADATA_TENSOR},
    },
}
SERVER_METADATA = {
    "type": "object",
    "required": ["name", "version", "extensions"],
    "properties": {"name": {"type": "string"}, "version": {"type": "string"}, "extensions": {"type": "array", "items": {"type": "string"}}},
}
ERROR = {"type": "object", "required": ["error"], "properties": {"error": {"type": "string"}}}


@pytest.fixture(scope="module")
def mug():
    cloud = read_point_cloud((EXAMPLES / "mug.ply").read_bytes(), "mug.ply")
    return cloud.points, cloud.labels


def request(points, class_id=4, labels=None, nested=False, **extra):
    inputs = [
        {"name": "points", "shape": [len(points), 3], "datatype": "FP32", "data": points.tolist() if nested else points.ravel().tolist()},
        {"name": "class_id", "shape": [1], "datatype": "INT32", "data": [class_id]},
    ]
    if labels is not None:
        inputs.append({"name": "labels", "shape": [len(labels)], "datatype": "INT32", "data": labels.tolist()})
    return {"id": "42", "inputs": inputs, **extra}


def test_health_and_metadata_answer_in_the_protocols_shapes(client):
    assert client.get("/v2/health/live").json() == {"live": True}
    assert client.get("/v2/health/ready").json() == {"ready": True}
    jsonschema.validate(client.get("/v2").json(), SERVER_METADATA)
    meta = client.get("/v2/models/graspseg").json()
    jsonschema.validate(meta, MODEL_METADATA)
    assert [t["name"] for t in meta["inputs"]] == ["points", "class_id", "labels"]
    assert meta["versions"] == [client.get("/model").json()["version"]]
    assert client.get("/v2/models/graspseg/ready").json() == {"name": "graspseg", "ready": True}
    for path in ("/v2/models/other", "/v2/models/other/ready"):
        r = client.get(path)
        assert r.status_code == 404
        jsonschema.validate(r.json(), ERROR)


@pytest.mark.parametrize("nested", [False, True])
def test_infer_gives_segments_labels_for_the_same_points(client, mug, nested):
    points, labels = mug
    r = client.post("/v2/models/graspseg/infer", json=request(points, labels=labels, nested=nested))
    assert r.status_code == 200, r.text
    answer = r.json()
    jsonschema.validate(answer, INFERENCE_RESPONSE)
    assert answer["model_name"] == "graspseg" and answer["id"] == "42"
    outputs = {o["name"]: o for o in answer["outputs"]}
    assert outputs["labels"]["shape"] == [len(points)] and outputs["labels"]["datatype"] == "INT32"
    assert outputs["graspable_probability"]["datatype"] == "FP32"
    segment = client.post("/segment", data={"class_id": "mug"}, files={"file": ("mug.ply", (EXAMPLES / "mug.ply").read_bytes())}).json()
    assert outputs["labels"]["data"] == segment["labels"]
    assert outputs["graspable_probability"]["data"] == segment["graspable_probability"]
    assert answer["parameters"]["iou"] == [segment["iou"]["graspable"], segment["iou"]["non_graspable"], segment["iou"]["mean"]]


def test_outputs_asked_for_and_parameters_are_honoured(client, mug):
    points, _ = mug
    body = request(points, class_id=4, outputs=[{"name": "labels"}], parameters={"orientation": "any"})
    answer = client.post("/v2/models/graspseg/infer", json=body).json()
    assert [o["name"] for o in answer["outputs"]] == ["labels"]
    assert "iou" not in answer["parameters"] and len(answer["parameters"]["up"]) == 3
    by_name = request(points)
    by_name["inputs"][1] = {"name": "class_id", "shape": [1], "datatype": "BYTES", "data": ["mug"]}
    assert client.post("/v2/models/graspseg/infer", json=by_name).status_code == 200


def _broken(points, edit):
    body = request(points)
    edit(body)
    return body


@pytest.mark.parametrize(
    ("edit", "status", "words"),
    [
        (lambda b: b["inputs"][0].update(shape=[len(b["inputs"][0]["data"]) // 3, 2]), 400, "shape [N, 3]"),
        (lambda b: b["inputs"][0].update(data=b["inputs"][0]["data"][:-1]), 400, "holds"),
        (lambda b: b["inputs"][0].update(datatype="BYTES"), 400, "FP32"),
        (lambda b: b["inputs"][0]["data"].__setitem__(0, "nan"), 400, "NaN"),
        (lambda b: b["inputs"].pop(1), 400, "'class_id'"),
        (lambda b: b["inputs"][1].update(data=[9]), 400, "out of range"),
        (lambda b: b.update(parameters={"orientation": "sideways"}), 400, "orientation"),
        (lambda b: b.update(parameters={"views": 99}), 400, "views"),
        (lambda b: b["inputs"][0].update(shape=[600_000, 3]), 413, "limit"),
        (lambda b: b.pop("inputs"), 400, "inputs"),
    ],
)
def test_bad_requests_get_the_protocols_error_form(client, mug, edit, status, words):
    r = client.post("/v2/models/graspseg/infer", json=_broken(mug[0], edit))
    assert r.status_code == status, r.text
    jsonschema.validate(r.json(), ERROR)
    assert words in r.json()["error"]


def test_a_body_that_is_not_json_and_an_unknown_model(client, mug):
    r = client.post("/v2/models/graspseg/infer", content=b"{not json", headers={"content-type": "application/json"})
    assert r.status_code == 400 and r.json() == {"error": "the request body is not JSON"}
    r = client.post("/v2/models/other/infer", json=request(mug[0]))
    assert r.status_code == 404 and "'graspseg'" in r.json()["error"]
    assert np.isfinite(mug[0]).all()
