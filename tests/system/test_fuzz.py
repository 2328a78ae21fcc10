"""Property-based fuzzing of the API from its own OpenAPI schema (schemathesis), against a
real server: whatever the schema lets a client send, the answer is never a 5xx, every
error has the design's body, every answer is valid against the schema the document gives
it, and meanwhile no event-loop callback of the server computes for more than
``LOOP_CPU_MS`` (:mod:`tests.helpers.loopwatch`) and ``/healthz`` answers a probe (a
process of its own) every time within a kubelet's default timeout of 1 s."""
import tempfile

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import response_schema_conformance

from app.main import create_app
from app.settings import Settings
from tests.helpers.loopwatch import slowest
from tests.helpers.probes import LivenessProcess
from tests.helpers.server import running_server

pytestmark = pytest.mark.slow
LIMITS = {"max_cells": 200_000, "max_request_bytes": 1 << 20, "max_timeout_ms": 2000,
          "default_timeout_ms": 500, "max_fleets": 1000}      # (sessions are never deleted)
LOOP_CPU_MS = 100                                 # the most one loop callback may compute
#: the cases come from the app's own OpenAPI document; they are sent to a real server
schema = schemathesis.openapi.from_asgi("/openapi.json", create_app(Settings(
    data_dir=tempfile.mkdtemp(prefix="fuzz-schema-"), warm_up=False, **LIMITS)))


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """The server, a liveness probe running for the module's life, and the file of the
    server's heavier loop callbacks."""
    watch = tmp_path_factory.mktemp("watch") / "callbacks.jsonl"
    with running_server(tmp_path_factory.mktemp("fuzz") / "data", loop_watch=watch,
                        **LIMITS) as (base, _), LivenessProcess(base) as live:
        watch.write_text("")                      # from ready on
        yield base, live, watch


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
    """Runs after the fuzz (file order): no heavy loop callback, and every probe meanwhile
    answered 200 within 1 s."""
    _, live, watch = served
    live.collect()
    if len(live.times) < 20:
        pytest.skip("the fuzz did not run in this session (the probe has nothing to judge)")
    assert live.failures == 0
    top = slowest(watch)
    print(f"worst /healthz {live.worst * 1000:.1f} ms over {len(live.times)} probes; "
          f"the loop's heaviest callbacks: {top}")
    assert not top or top[0]["own_ms"] < LOOP_CPU_MS, top
    assert live.worst < 1.0, f"worst /healthz {live.worst * 1000:.0f} ms"
