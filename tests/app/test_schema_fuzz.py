"""Schema-driven API testing: schemathesis generates requests from the served OpenAPI spec.

Bounded (a fixed number of examples per operation) so it fits in CI: no 5xx anywhere, and
every response must match the status codes and schemas the spec documents. The check that
schema-valid data is accepted is left out: the spec types an upload as any bytes and the class
as any string, while the service rightly rejects bytes that are no point cloud (415) and names
that are no class (422).
"""

import schemathesis
from hypothesis import HealthCheck, given
from hypothesis import settings as hypothesis_settings

from app.main import create_app, load_model

EXAMPLES_PER_OPERATION = 15


def test_every_operation_matches_its_spec(settings):
    app = create_app(settings)
    load_model(app.state.service)  # what the lifespan does, so /segment is ready
    schema = schemathesis.openapi.from_asgi("/openapi.json", app)
    operations = [result.ok() for result in schema.get_all_operations()]
    assert {op.path for op in operations} >= {"/segment", "/healthz", "/readyz", "/model", "/classes", "/metrics"}
    for operation in operations:

        @given(operation.as_strategy())
        @hypothesis_settings(max_examples=EXAMPLES_PER_OPERATION, deadline=None, suppress_health_check=list(HealthCheck))
        def check(case):
            case.call_and_validate(excluded_checks=[schemathesis.checks.positive_data_acceptance])

        check()
