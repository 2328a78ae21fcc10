"""The typed client has a method for every operation of /openapi.json (each method names
its operation), so a new route cannot ship without one."""
import inspect

from planner_client import AsyncPlannerClient, PlannerClient
from tests.helpers.api import client

#: operations that are another's alias (POST /plan is POST /v1/plan)
ALIASES = {"plan_alias"}


def _covered(cls) -> set[str]:
    return {getattr(fn, "operation_id") for _, fn in inspect.getmembers(cls)
            if callable(fn) and hasattr(fn, "operation_id")}


def test_every_operation_has_a_client_method(tmp_path):
    with client(tmp_path) as c:
        spec = c.get("/openapi.json").json()
    operations = {o["operationId"] for p in spec["paths"].values() for o in p.values()}
    assert operations - ALIASES, "no operations found"
    for cls in (PlannerClient, AsyncPlannerClient):
        missing = operations - ALIASES - _covered(cls)
        assert not missing, f"{cls.__name__} lacks {sorted(missing)}"
        assert not _covered(cls) - operations, "a client method names no operation"
