"""The error handlers no route reaches on purpose: a wrong method, and a failure inside the app."""

from fastapi.testclient import TestClient

from app.main import create_app


def test_a_wrong_method_gets_405_in_the_error_form(client):
    r = client.post("/healthz")
    assert r.status_code == 405
    assert r.json()["error"] == "method_not_allowed" and r.json()["detail"]


def test_an_unexpected_failure_is_a_500_in_the_error_form_and_the_service_lives_on(settings):
    app = create_app(settings)

    @app.get("/boom")
    def boom() -> None:
        raise RuntimeError("a bug")

    with TestClient(app, raise_server_exceptions=False) as c:
        r = c.get("/boom")
        assert r.status_code == 500
        assert r.json() == {"error": "internal_error", "detail": "the server failed on this request; it has been logged"}
        assert "a bug" not in r.text  # internals are logged, not sent
        assert c.get("/readyz").status_code == 200
