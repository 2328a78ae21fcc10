"""Following fleet sessions over HTTP: ``follow`` at creation, steps without observations,
``POST /v1/fleets/{id}/progress`` (GO or STOP, its refusals), and a progress call that
lands while a step plans: the step stages its window on the newer executor."""
import orjson

from planner_core.fleet.session import FleetSession
from planner_core.fleet.session_execution import SessionExecution
from tests.helpers.api import assert_error

ROWS = ["........", "........", "........"]
ROBOTS = [{"id": "a", "cell": {"x": 0, "y": 1}, "heading": 0},
          {"id": "b", "cell": {"x": 1, "y": 1}, "heading": 0}]


def _session(c, **options):
    assert c.put("/v1/maps/lane", json={"map": {"format": "rows", "rows": ROWS}}
                 ).status_code in (200, 201)
    r = c.post("/v1/fleets", json={"map_id": "lane", "robots": ROBOTS, "follow": True,
                                   "rollouts": 2, "step_ms": 2000, **options})
    assert r.status_code == 201, r.text
    assert r.json()["follow"] is True
    return r.headers["location"]


def test_the_progress_protocol(c):
    fleet = _session(c)
    before = c.post(fleet + "/progress", json={}).json()
    assert before["step"] == -1 and all(not r["go"] and r["action"] is None
                                        for r in before["robots"])
    c.post(fleet + "/errands", json={"errands": [
        {"id": "e", "cells": [{"x": 6, "y": 1}], "robot": "b"}]})
    step = c.post(fleet + "/step", json={"step": 0})
    assert step.status_code == 200, step.text
    b = next(r for r in step.json()["robots"] if r["id"] == "b")
    assert b["first"] == 0 and b["actions"][0] == "F"
    go = c.post(fleet + "/progress", json={"robots": [{"id": "b", "done": 0}]}).json()
    rows = {r["id"]: r for r in go["robots"]}
    assert go["step"] == 0 and rows["b"]["go"] and rows["b"]["action"] == "F"
    moved = c.post(fleet + "/progress", json={"robots": [{"id": "b", "done": 1}]})
    assert moved.status_code == 200
    assert c.post(fleet + "/progress", json={"robots": [{"id": "b", "done": 1}]}
                  ).content == moved.content                       # a retry: the same
    again = c.post(fleet + "/step", json={"step": 1})
    assert next(r for r in again.json()["robots"] if r["id"] == "b")["first"] == 1
    assert c.get(fleet).json()["robots"][1]["cell"] == {"x": 2, "y": 1}


def test_progress_refuses_what_cannot_be(c):
    fleet = _session(c)
    assert_error(c.post(fleet + "/progress", json={"robots": [{"id": "b", "done": 3}]}),
                 422, "OBSERVATION_CONFLICT")
    assert_error(c.post(fleet + "/progress", json={"robots": [{"id": "zz", "done": 0}]}),
                 422, "OBSERVATION_CONFLICT")
    assert_error(c.post(fleet + "/progress", json={"robots": [{"id": "b", "done": -1}]}),
                 422, "INVALID_REQUEST")
    assert_error(c.post(fleet + "/progress", json={"robots": [{"id": "b", "done": "1"}]}),
                 422, "INVALID_REQUEST")
    assert_error(c.post("/v1/fleets/nope/progress", json={}), 404, "UNKNOWN_FLEET")
    big = {"robots": [{"id": "b", "done": 0}] * 300}       # 2 robots: 4 KiB + 256 bytes
    assert_error(c.post(fleet + "/progress", json=big), 413, "PAYLOAD_TOO_LARGE")
    lockstep = c.post("/v1/fleets", json={"map_id": "lane", "robots": ROBOTS}
                      ).headers["location"]
    assert_error(c.post(lockstep + "/progress", json={}), 422, "INVALID_REQUEST")
    assert_error(c.post(lockstep + "/step", json={"step": 0}), 422, "INVALID_REQUEST")


def test_progress_during_a_step_is_kept_and_the_window_staged_after_it(c, monkeypatch):
    fleet = _session(c)
    fid = fleet.rsplit("/", 1)[1]
    c.post(fleet + "/errands", json={"errands": [
        {"id": "e", "cells": [{"x": 7, "y": 1}], "robot": "b"}]})
    c.post(fleet + "/step", json={"step": 0})
    sessions = c.app.state.svc.resources.fleets.sessions
    real = FleetSession._step_following
    landed = []

    def planning(self, *args, **kw):
        out = real(self, *args, **kw)
        if not landed:                 # b's first action is reported while step 1 plans
            landed.append(c.post(fleet + "/progress",
                                 json={"robots": [{"id": "b", "done": 1}]}).status_code)
        return out

    monkeypatch.setattr(FleetSession, "_step_following", planning)
    r = c.post(fleet + "/step", json={"step": 1})
    assert landed == [200] and r.status_code == 200, r.text
    b = next(x for x in r.json()["robots"] if x["id"] == "b")
    assert b["first"] == 1             # staged on the executor the progress call wrote
    _, (raw,) = sessions.get(fid, "exec")
    x = SessionExecution.loads(raw)
    assert x.step == 1 and int(x.arrays["done"][1]) == 1
    assert x.staged_lists()[1] == [{"F": 0, "R": 1, "C": 2, "W": 3}[a] for a in b["actions"]]
    assert orjson.loads(c.post(fleet + "/step", json={"step": 1}).content) == r.json()
