"""The fleet session as a library object, without a server: the step protocol (retry,
stale, ahead, conflicting observations leave it unchanged), errands that get done under
the test's own motion rules, and a stored state that steps as the live one does."""
import numpy as np
import orjson
import pytest

from planner_core import Grid
from planner_core.grid import OneMap
from planner_core.budget import Deadline
from planner_core.errors import ObservationConflict, StepConflict
from planner_core.fleet.session import FleetSession, Observation
from planner_core.fleet.lifelong import SessionPlanners

ROWS = ["........",
        ".@@..@@.",
        "........",
        ".@@..@@.",
        "........"]
AHEAD = {0: (1, 0), 1: (0, 1), 2: (-1, 0), 3: (0, -1)}


class E:
    """An errand as a caller gives it."""

    def __init__(self, eid, cells, robot=None):
        self.id, self.cells, self.priority, self.robot = eid, cells, 0.0, robot


def _grid():
    return Grid(np.array([[ch == "@" for ch in r] for r in ROWS]))


def _do(x, y, h, a):
    """The test's own MAPF_T rules."""
    if a == "F":
        return x + AHEAD[h][0], y + AHEAD[h][1], h
    return x, y, {"R": (h + 1) % 4, "C": (h + 3) % 4, "W": h}[a]


def _session(rollouts=2):
    maps = OneMap(_grid())
    s = FleetSession.create(maps, "m", [Observation("a", {"x": 0, "y": 0}, heading=0),
                                        Observation("b", {"x": 7, "y": 4}, heading=2)],
                            rollouts=rollouts)
    return s, maps, SessionPlanners()


def _obs(states):
    return [Observation(rid, {"x": x, "y": y}, heading=h) for rid, (x, y, h) in states.items()]


def test_the_step_protocol_in_process():
    s, maps, planners = _session()
    states = {"a": (0, 0, 0), "b": (7, 4, 2)}
    first = s.step(0, _obs(states), Deadline.after_ms(2000), maps, planners)
    assert orjson.loads(first)["step"] == 0 and s.next_step == 1
    # a retry answers exactly what the step answered; other observations under the same
    # number are not a retry
    assert s.step(0, _obs(states), Deadline(), maps, planners) == first
    with pytest.raises(StepConflict) as e:
        s.step(0, _obs({"a": (1, 0, 0), "b": (7, 4, 2)}), Deadline(), maps, planners)
    assert e.value.details["reason"] == "changed"
    before = s.dumps()
    for t, reason in ((5, "ahead"), (-1, "stale")):
        with pytest.raises(StepConflict) as e:
            s.step(t, _obs(states), Deadline(), maps, planners)
        assert e.value.details["reason"] == reason
    for bad, reason in (({"a": (1, 1, 0), "b": (7, 4, 2)}, "blocked"),
                        ({"a": (7, 4, 0), "b": (7, 4, 2)}, "shared_cell"),
                        ({"a": (4, 0, 0), "b": (7, 4, 2)}, "jump"),
                        ({"a": (0, 0, 0)}, "robots")):
        with pytest.raises(ObservationConflict) as e:
            s.step(1, _obs(bad), Deadline(), maps, planners)
        assert e.value.details["reason"] == reason
    assert s.dumps() == before                       # nothing changed


def test_errands_get_done_and_a_stored_session_steps_as_the_live_one():
    s, maps, planners = _session()
    accepted, refused = s.add_errands([E("e1", [{"x": 7, "y": 0}, {"x": 0, "y": 4}]),
                                       E("e2", [{"x": 1, "y": 1}]),
                                       E("e3", [{"x": 3, "y": 2}], robot="zz")],
                                      maps, planners)
    assert accepted == ["e1"]
    assert {r["id"]: r["error"]["details"].get("reason") for r in refused} == \
        {"e2": "unreachable", "e3": None}
    twin = FleetSession.loads(s.dumps())
    states = {"a": (0, 0, 0), "b": (7, 4, 2)}
    done = None
    for t in range(60):
        body = orjson.loads(s.step(t, _obs(states), Deadline.after_ms(3000), maps,
                                   planners))
        other = orjson.loads(twin.step(t, _obs(states), Deadline.after_ms(3000), maps,
                                       SessionPlanners()))
        assert {**other, "planning_ms": 0} == {**body, "planning_ms": 0}
        acts = {r["id"]: r["actions"][0] for r in body["robots"]}
        after = {rid: _do(*states[rid], acts[rid]) for rid in states}
        cells = [(x, y) for x, y, _ in after.values()]
        assert len(set(cells)) == len(cells)
        assert all(not _grid().blocked[y, x] for x, y in cells)
        states = after
        if body["finished"]:
            done = t
            break
    assert done is not None, "the errand was never finished"
    assert s.counts()["done"] == 1
    assert [r["status"] for r in s.errand_rows()] == ["done"]
