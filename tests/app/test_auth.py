from fastapi.testclient import TestClient

from app.main import create_app


def test_api_key_guards_segment_and_model_only(settings):
    with TestClient(create_app(settings.model_copy(update={"api_key": "s3cret"}))) as c:
        assert c.get("/model").status_code == 401
        assert c.get("/model", headers={"Authorization": "Bearer wrong"}).status_code == 401
        assert c.get("/model", headers={"Authorization": "Bearer s3cret"}).status_code == 200
        assert c.get("/model", headers={"X-API-Key": "s3cret"}).status_code == 200
        r = c.post("/segment", data={"class_id": "mug"}, files={"file": ("a.txt", b"0 0 0\n")})
        assert r.status_code == 401 and r.json()["error"] == "unauthorized"
        for probe in ("/healthz", "/readyz", "/metrics"):
            assert c.get(probe).status_code == 200
