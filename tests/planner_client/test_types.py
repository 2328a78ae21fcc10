"""``planner_client.types`` is what ``planner_client.typegen`` writes from the service's
OpenAPI document: the client's types cannot drift from the server's schemas."""
import typing

import planner_client.types as types
from planner_client import typegen


def test_the_committed_types_are_the_generated_ones():
    assert typegen.TYPES.read_text() == typegen.render(typegen.service_document()), \
        "run: python -m planner_client.typegen --write"


def test_every_type_resolves_and_the_answers_are_there():
    for name in dir(types):
        t = getattr(types, name)
        if isinstance(t, type) and getattr(t, "__module__", "") == types.__name__:
            typing.get_type_hints(t)
    hints = typing.get_type_hints(types.PlanResponse)
    assert {"path", "metrics", "optimal", "map_version"} <= set(hints)
    assert typing.get_type_hints(types.Job)["status"] == typing.Literal[
        "queued", "running", "done", "failed", "cancelled"]
