"""Property-based fuzzing of the API from its own OpenAPI schema (schemathesis), against a
real server: whatever the schema lets a client send, the answer is never a 5xx, every
error has the design's body, every answer is valid against the schema the document gives
it, and meanwhile ``/healthz`` answers a probe (a process of its own) within 100 ms."""
import tempfile

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import response_schema_conformance

from app.main import create_app
from app.settings import Settings
from tests.helpers.probes import LivenessProcess
from tests.helpers.server import running_server

pytestmark = pytest.mark.slow
LIMITS = {"max_cells": 200_000, "max_request_bytes": 1 << 20, "max_timeout_ms": 2000,
          "default_timeout_ms": 500, "max_fleets": 1000}      # (sessions are never deleted)
#: the cases come from the app's own OpenAPI document; they are sent to a real server
schema = schemathesis.openapi.from_asgi("/openapi.json", create_app(Settings(
    data_dir=tempfile.mkdtemp(prefix="fuzz-schema-"), warm_up=False, **LIMITS)))


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """The server, and a liveness probe running for the module's life."""
    with running_server(tmp_path_factory.mktemp("fuzz") / "data", **LIMITS) as (base, _), \
            LivenessProcess(base) as live:
        yield base, live


@schema.parametrize()
@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
def test_no_server_errors_and_error_bodies(case, served):
    response = case.call(base_url=served[0], timeout=30)
    assert response.status_code < 500, (case.method, case.path, response.text[:500])
    case.validate_response(response, checks=[response_schema_conformance])
    if response.status_code >= 400:
        body = response.json()
        assert set(body) == {"error"}, body
        err = body["error"]
        assert isinstance(err["code"], str) and err["code"].isupper()
        assert isinstance(err["message"], str) and isinstance(err["details"], dict)


def test_liveness_held_during_the_fuzz(served):
    """Runs after the fuzz (file order): every probe meanwhile answered 200 within 100 ms."""
    _, live = served
    live.collect()
    if len(live.times) < 20:
        pytest.skip("the fuzz did not run in this session (the probe has nothing to judge)")
    assert live.failures == 0
    print(f"worst /healthz {live.worst * 1000:.1f} ms over {len(live.times)} probes")
    assert live.worst < 0.1, f"worst /healthz {live.worst * 1000:.0f} ms"
