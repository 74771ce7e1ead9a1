"""The client and its command against a live test server on loopback (random weights)."""

import json

import httpx
import pytest

from client.api import GraspsegClient, GraspsegError
from client.cli import main
from model.io.pointcloud import read_point_cloud
from tests.conftest import EXAMPLES, soak

pytestmark = pytest.mark.slow  # a real server process


@pytest.fixture(scope="module")
def server(random_weights):
    port = soak.free_port()
    proc = soak.start_server(random_weights, port)
    yield f"http://127.0.0.1:{port}"
    proc.terminate()
    proc.wait(30)


def test_segment_gives_the_services_answer_and_a_ply(server, tmp_path):
    with GraspsegClient(server) as client:
        assert client.ready() and [c["name"] for c in client.classes()][:2] == ["bottle", "eyeglasses"]
        answer = client.segment(EXAMPLES / "knife.npy", "knife", labels=EXAMPLES / "knife_labels.txt")
        direct = httpx.post(
            f"{server}/segment",
            data={"class_id": "knife"},
            files={
                "file": ("knife.npy", (EXAMPLES / "knife.npy").read_bytes()),
                "labels": ("l.txt", (EXAMPLES / "knife_labels.txt").read_bytes()),
            },
        ).json()
        assert answer["labels"] == direct["labels"] and answer["iou"] == direct["iou"]
        ply = client.segment_ply((EXAMPLES / "mug.ply").read_bytes(), 4, filename="mug.ply")
        assert len(read_point_cloud(ply, "a.ply").points) == 2048


def test_an_error_answer_is_raised_with_its_status_code_and_detail(server):
    with GraspsegClient(server) as client, pytest.raises(GraspsegError) as info:
        client.segment(EXAMPLES / "mug.ply", "cup")
    assert info.value.status == 422 and info.value.code == "invalid_class" and "unknown class 'cup'" in info.value.detail


def test_a_503_is_retried_after_the_servers_retry_after(monkeypatch):
    calls = []

    def handler(request):
        calls.append(request.url.path)
        if len(calls) < 3:
            return httpx.Response(503, headers={"Retry-After": "0"}, json={"error": "overloaded", "detail": "queue full"})
        return httpx.Response(200, json={"ok": True})

    client = GraspsegClient("http://graspseg.test", retries=3)
    client._http = httpx.Client(base_url="http://graspseg.test", transport=httpx.MockTransport(handler))
    assert client.segment(b"1 2 3\n", "mug", filename="c.txt") == {"ok": True} and len(calls) == 3
    calls.clear()
    client.retries = 1
    with pytest.raises(GraspsegError) as info:
        client.segment(b"1 2 3\n", "mug")
    assert info.value.status == 503 and len(calls) == 2


def test_an_unreachable_service_says_so():
    with GraspsegClient(f"http://127.0.0.1:{soak.free_port()}", retries=0) as client, pytest.raises(GraspsegError) as info:
        client.classes()
    assert info.value.code == "unreachable" and "is the service running" in info.value.detail


def test_the_command_prints_a_summary_json_and_writes_a_ply(server, tmp_path, capsys):
    out = tmp_path / "mug_segmented.ply"
    assert main(["--url", server, "segment", str(EXAMPLES / "mug.ply"), "--class", "mug", "--out", str(out)]) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith("mug.ply: ") and "of 2048 points graspable" in line and "IoU" in line
    assert len(read_point_cloud(out.read_bytes(), "o.ply").points) == 2048
    assert main(["--url", server, "segment", str(EXAMPLES / "knife.npy"), "--class", "3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["class_name"] == "knife"
    assert main(["--url", server, "segment", str(EXAMPLES / "mug.ply"), "--class", "cup"]) == 1
    assert "error: 422 invalid_class" in capsys.readouterr().err
