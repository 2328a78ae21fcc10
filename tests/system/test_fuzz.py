"""Property-based fuzzing of the API from its own OpenAPI schema (schemathesis): whatever
the schema lets a client send, the answer is never a 5xx, every error has the design's
body, and every answer is valid against the schema the document gives it."""
import pytest
import tempfile

import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import response_schema_conformance

from app.main import create_app
from app.settings import Settings

pytestmark = pytest.mark.slow

APP = create_app(Settings(data_dir=tempfile.mkdtemp(prefix="fuzz-"), warm_up=False,
                          max_cells=200_000, max_request_bytes=1 << 20, max_timeout_ms=2000,
                          default_timeout_ms=500))
schema = schemathesis.openapi.from_asgi("/openapi.json", APP)


@schema.parametrize()
@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
def test_no_server_errors_and_error_bodies(case):
    response = case.call()
    assert response.status_code < 500, (case.method, case.path, response.text[:500])
    case.validate_response(response, checks=[response_schema_conformance])
    if response.status_code >= 400:
        body = response.json()
        assert set(body) == {"error"}, body
        err = body["error"]
        assert isinstance(err["code"], str) and err["code"].isupper()
        assert isinstance(err["message"], str) and isinstance(err["details"], dict)
