from fastapi.testclient import TestClient

from app.main import create_app


def test_readiness_before_and_after_loading(settings):
    app = create_app(settings)
    cold = TestClient(app)  # no context manager: the lifespan (model loading) has not run
    assert cold.get("/healthz").status_code == 200
    r = cold.get("/readyz")
    assert r.status_code == 503 and r.json()["error"] == "not_ready" and r.headers["retry-after"]
    assert cold.post("/segment", data={"class_id": "mug"}, files={"file": ("a.ply", b"x")}).status_code == 503
    with TestClient(app) as warm:
        assert warm.get("/readyz").json() == {"status": "ready"}


def test_tampered_weights_stop_start_up(random_weights, tmp_path, settings):
    import pytest

    bad = tmp_path / "w.pt"
    bad.write_bytes(random_weights.read_bytes() + b"tamper")
    bad.with_suffix(".json").write_text(random_weights.with_suffix(".json").read_text())
    app = create_app(settings.model_copy(update={"weights": bad}))
    with pytest.raises(Exception, match="sha256"):
        with TestClient(app):
            pass


def test_model_classes_metrics(client):
    card = client.get("/model").json()
    assert card["name"] == "graspseg-enhanced-dgcnn" and len(card["sha256"]) == 64
    classes = client.get("/classes").json()
    assert [c["name"] for c in classes][4] == "mug" and classes[4]["graspable"] == "handle"
    client.get("/healthz")
    text = client.get("/metrics").text
    assert "graspseg_requests_total" in text and 'route="/healthz"' in text
    assert "graspseg_in_flight_requests" in text and "graspseg_stage_seconds" in text


def test_unknown_route_is_json(client):
    r = client.get("/nope")
    assert r.status_code == 404 and r.json()["error"] == "not_found"


def test_full_queue_answers_503_with_retry_after(settings):
    from tests.conftest import EXAMPLES

    with TestClient(create_app(settings.model_copy(update={"max_queue": 0, "retry_after_s": 3}))) as c:
        r = c.post("/segment", data={"class_id": "mug"}, files={"file": ("m.ply", (EXAMPLES / "mug.ply").read_bytes())})
        assert r.status_code == 503 and r.json()["error"] == "overloaded" and r.headers["retry-after"] == "3"
        assert 'graspseg_errors_total{kind="overloaded"} 1.0' in c.get("/metrics").text


def test_the_viewer_page_and_its_vendored_scripts_are_served_from_the_service(client):
    for path in ("/", "/viewer"):
        page = client.get(path)
        assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
        assert "script-src 'self'" in page.headers["content-security-policy"]
        assert "https://" not in page.text and "http://" not in page.text  # nothing from a CDN
    for script in ("/static/viewer.js", "/static/vendor/three/three.module.min.js", "/static/vendor/three/OrbitControls.js"):
        response = client.get(script)
        assert response.status_code == 200 and "javascript" in response.headers["content-type"], script
    assert "/" not in client.get("/openapi.json").json()["paths"]  # the page is not part of the API
