import json

from app.openapi_export import DEFAULT_OUT, spec_text


def test_committed_spec_matches_the_app(client):
    assert DEFAULT_OUT.exists(), "run `graspseg-openapi` to write openapi/openapi.json"
    assert DEFAULT_OUT.read_text() == spec_text(), "openapi/openapi.json is stale: run `graspseg-openapi`"
    served = client.get("/openapi.json").json()
    assert served == json.loads(DEFAULT_OUT.read_text())
    assert "/segment" in served["paths"] and "SegmentResponse" in served["components"]["schemas"]
