"""Fleet sessions (/v1/fleets): the step protocol, robots that run late, map edits during
a session, and expiry. The robots here are simulated by the test's own rules (MAPF_T and
omni moves, written below), which share no code with the planner."""
import threading
import time

import numpy as np
import pytest

from tests.helpers.api import assert_error, client

AHEAD = {0: (1, 0), 1: (0, 1), 2: (-1, 0), 3: (0, -1)}
OMNI = {"east": (1, 0), "south": (0, 1), "west": (-1, 0), "north": (0, -1), "wait": (0, 0)}


def do(state, action):
    """A robot's (x, y, heading) after an action, by the test's rules."""
    x, y, h = state
    if action in OMNI:
        dx, dy = OMNI[action]
        return x + dx, y + dy, h
    if action == "F":
        dx, dy = AHEAD[h]
        return x + dx, y + dy, h
    if action == "R":
        return x, y, (h + 1) % 4
    if action == "C":
        return x, y, (h + 3) % 4
    assert action == "W", action
    return x, y, h


def collisions(before, after, blocked):
    """What is wrong with a joint move: a robot off the free cells, two on one cell, a
    swap."""
    h, w = blocked.shape
    out = []
    cells = [(a[0], a[1]) for a in after]
    for i, (x, y) in enumerate(cells):
        if not (0 <= x < w and 0 <= y < h) or blocked[y, x]:
            out.append(f"robot {i} off the free cells at {(x, y)}")
    if len(set(cells)) < len(cells):
        out.append("two robots on one cell")
    now = {(b[0], b[1]): i for i, b in enumerate(before)}
    for i, c in enumerate(cells):
        j = now.get(c)
        if j is not None and j != i and (after[j][0], after[j][1]) == (before[i][0],
                                                                        before[i][1]):
            out.append(f"robots {i} and {j} swap")
    return out


def _map(c, name, rows):
    r = c.put(f"/v1/maps/{name}", json={"map": {"format": "rows", "rows": rows}})
    assert r.status_code in (200, 201), r.text
    return np.array([[ch == "@" for ch in row] for row in rows])


def _robots(states, ids):
    return [{"id": rid, "cell": {"x": int(x), "y": int(y)}, "heading": int(h)}
            for rid, (x, y, h) in zip(ids, states)]


ROOM = ["............", "..@@....@@..", "............", "..@@....@@..", "............",
        "............"]


def test_the_step_protocol(tmp_path):
    with client(tmp_path) as c:
        _map(c, "room", ROOM)
        states = [(0, 0, 0), (11, 0, 2), (0, 5, 3), (11, 5, 1)]
        ids = ["a", "b", "c", "d"]
        r = c.post("/v1/fleets", json={"map_id": "room", "robots": _robots(states, ids),
                                       "step_ms": 50})
        assert r.status_code == 201, r.text
        fid = r.json()["fleet_id"]
        assert r.headers["location"] == f"/v1/fleets/{fid}"
        assert r.json()["step"] == 0 and r.json()["map_version"] == "room@1"
        r = c.post(f"/v1/fleets/{fid}/errands", json={"errands": [
            {"id": "e1", "cells": [{"x": 5, "y": 2}, {"x": 6, "y": 4}]},
            {"id": "wall", "cells": [{"x": 2, "y": 1}]},
            {"id": "e2", "cells": [{"x": 1, "y": 4}], "robot": "b", "priority": 5}]})
        assert r.status_code == 200, r.text
        assert r.json()["accepted"] == ["e1", "e2"]
        (refused,) = r.json()["refused"]
        assert refused["id"] == "wall" and refused["error"]["details"]["reason"] == \
            "unreachable"
        again = c.post(f"/v1/fleets/{fid}/errands", json={"errands": [
            {"id": "e1", "cells": [{"x": 0, "y": 2}]}]})
        assert again.json()["refused"][0]["error"]["details"]["reason"] == "duplicate"

        first = c.post(f"/v1/fleets/{fid}/step", json={"step": 0,
                                                       "robots": _robots(states, ids)})
        assert first.status_code == 200, first.text
        body = first.json()
        assert body["step"] == 0 and [r["id"] for r in body["robots"]] == ids
        assert all(len(r["actions"]) == 3 for r in body["robots"])
        assert {"errand": "e2", "robot": "b"} in body["assigned"]
        retry = c.post(f"/v1/fleets/{fid}/step", json={"step": 0,
                                                       "robots": _robots(states, ids)})
        assert retry.status_code == 200 and retry.content == first.content
        other = [(states[0][0] + 1, states[0][1], states[0][2])] + states[1:]
        e = assert_error(c.post(f"/v1/fleets/{fid}/step", json={
            "step": 0, "robots": _robots(other, ids)}), 409, "STEP_CONFLICT")
        assert e["details"]["reason"] == "changed"      # not a retry: said, not answered
        moved = [do(s, r["actions"][0]) for s, r in zip(states, body["robots"])]

        # observations that cannot be true: 422 naming the robots, the session unchanged
        stacked = [moved[0], moved[0], moved[2], moved[3]]
        e = assert_error(c.post(f"/v1/fleets/{fid}/step", json={
            "step": 1, "robots": _robots(stacked, ids)}), 422, "OBSERVATION_CONFLICT")
        assert set(e["details"]["robots"]) == {"a", "b"}
        jumped = [(moved[0][0] + 3, moved[0][1], moved[0][2])] + moved[1:]
        e = assert_error(c.post(f"/v1/fleets/{fid}/step", json={
            "step": 1, "robots": _robots(jumped, ids)}), 422, "OBSERVATION_CONFLICT")
        assert e["details"]["robots"] == ["a"]
        on_wall = moved[:3] + [(8, 1, 0)]
        assert_error(c.post(f"/v1/fleets/{fid}/step", json={
            "step": 1, "robots": _robots(on_wall, ids)}), 422, "OBSERVATION_CONFLICT")
        assert_error(c.post(f"/v1/fleets/{fid}/step", json={
            "step": 1, "robots": _robots(moved[:3], ids[:3])}), 422, "OBSERVATION_CONFLICT")
        info = c.get(f"/v1/fleets/{fid}").json()
        assert info["step"] == 1
        assert [(r["cell"]["x"], r["cell"]["y"]) for r in info["robots"]] == \
            [s[:2] for s in states]

        nxt = c.post(f"/v1/fleets/{fid}/step", json={"step": 1,
                                                     "robots": _robots(moved, ids)})
        assert nxt.status_code == 200, nxt.text
        e = assert_error(c.post(f"/v1/fleets/{fid}/step", json={
            "step": 0, "robots": _robots(states, ids)}), 409, "STEP_CONFLICT")
        assert e["details"]["reason"] == "stale"
        e = assert_error(c.post(f"/v1/fleets/{fid}/step", json={
            "step": 7, "robots": _robots(moved, ids)}), 409, "STEP_CONFLICT")
        assert e["details"]["reason"] == "ahead"
        events = c.get(f"/v1/fleets/{fid}/events", params={"limit": 1})
        assert events.headers["content-type"].startswith("text/event-stream")
        from planner_client.client import server_events
        (ev,) = server_events(events.text)
        assert ev["event"] == "step" and ev["data"]["step"] == 1
        assert ev["data"]["counts"]["robots"] == 4
        assert [(r["x"], r["y"]) for r in ev["data"]["robots"]] == [m[:2] for m in moved]
        assert ev["id"] == "1"                       # its step: what Last-Event-ID resumes
        (ev,) = server_events(c.get(f"/v1/fleets/{fid}/events", params={"limit": 1},
                                    headers={"Last-Event-ID": "0"}).text)
        assert ev["id"] == "1"
        resumed: list = []
        follower = threading.Thread(target=lambda: resumed.extend(server_events(c.get(
            f"/v1/fleets/{fid}/events", params={"limit": 1},
            headers={"Last-Event-ID": "1"}).text)))
        follower.start()                         # it has step 1: it waits for step 2
        time.sleep(0.3)
        assert not resumed
        assert c.post(f"/v1/fleets/{fid}/step", json={"step": 2, "robots": _robots(
            moved, ids)}).status_code == 200
        follower.join(30)
        assert [e["id"] for e in resumed] == ["2"], resumed
        e = assert_error(c.get(f"/v1/fleets/{fid}/events", headers={"Last-Event-ID": "x"}),
                         422, "INVALID_REQUEST")
        assert c.delete(f"/v1/fleets/{fid}").status_code == 204
        assert_error(c.get(f"/v1/fleets/{fid}"), 404, "UNKNOWN_FLEET")
        assert_error(c.get(f"/v1/fleets/{fid}/events"), 404, "UNKNOWN_FLEET")
        assert_error(c.post("/v1/fleets", json={"map_id": "room", "robots": _robots(
            [(2, 1, 0)], ["x"])}), 422, "OBSERVATION_CONFLICT")


def test_distance_tables_past_the_bound_are_refused_not_crashed_on(tmp_path):
    """A session whose robots' distance tables would pass PLANNER_FLEET_TABLE_BYTES is
    refused at once; a map edit that frees enough cells to pass it makes the step a 422."""
    half = ["." * 200 if y < 100 else "@" * 200 for y in range(200)]
    with client(tmp_path, fleet_table_bytes=1 << 20) as c:
        _map(c, "yard", half)
        robots = _robots([(k, 0, 0) for k in range(14)], [f"r{k}" for k in range(14)])
        r = c.post("/v1/fleets", json={"map_id": "yard", "robots": robots, "step_ms": 50})
        assert r.status_code == 201, r.text            # 14 x 20,000 cells x 2 bytes fit
        fid = r.json()["fleet_id"]
        assert c.post(f"/v1/fleets/{fid}/step", json={"step": 0, "robots": robots}
                      ).status_code == 200
        wide = robots + _robots([(k, 1, 0) for k in range(30)], [f"s{k}" for k in range(30)])
        e = assert_error(c.post("/v1/fleets", json={"map_id": "yard", "robots": wide}), 422,
                         "INVALID_REQUEST")
        assert e["details"]["max_bytes"] == 1 << 20
        clear = [{"op": "clear", "rect": {"x0": 0, "y0": 100, "x1": 199, "y1": 199}}]
        assert c.patch("/v1/maps/yard", json={"operations": clear}).status_code == 200
        e = assert_error(c.post(f"/v1/fleets/{fid}/step", json={"step": 1, "robots": robots}),
                         422, "INVALID_REQUEST")
        assert e["details"]["cells"] == 40_000


def test_a_session_holds_a_bounded_number_of_open_errands(tmp_path):
    """Past PLANNER_MAX_SESSION_ERRANDS open errands (waiting or assigned), errands are
    refused saying so, and taken again once some end: every step's work and the state's
    size stay bounded."""
    with client(tmp_path, max_session_errands=3) as c:
        _map(c, "room", ROOM)
        robots = _robots([(0, 0, 0)], ["a"])
        fid = c.post("/v1/fleets", json={"map_id": "room", "robots": robots}
                     ).json()["fleet_id"]
        r = c.post(f"/v1/fleets/{fid}/errands", json={"errands": [
            {"id": f"e{k}", "cells": [{"x": 1, "y": 0}]} for k in range(5)]}).json()
        assert r["accepted"] == ["e0", "e1", "e2"]
        assert [(x["id"], x["error"]["details"]["reason"]) for x in r["refused"]] == \
            [("e3", "full"), ("e4", "full")]
        assert r["refused"][0]["error"]["details"]["max_errands"] == 3
        states, t = [(0, 0, 0)], 0
        while not c.get(f"/v1/fleets/{fid}").json()["counts"]["done"]:   # e0 gets done
            body = c.post(f"/v1/fleets/{fid}/step", json={
                "step": t, "robots": _robots(states, ["a"])}).json()
            states = [do(states[0], body["robots"][0]["actions"][0])]
            t += 1
            assert t < 30
        again = c.post(f"/v1/fleets/{fid}/errands", json={"errands": [
            {"id": "e5", "cells": [{"x": 2, "y": 0}]}, {"id": "e6", "cells": [{"x": 2, "y": 0}]}]})
        assert again.json()["accepted"] == ["e5"]


def test_sessions_expire_when_idle_and_free_what_they_held(tmp_path):
    """An idle session expires, and its planner (its distance tables) is freed with it,
    as a deleted session's is."""
    from planner_core import compiled
    compiled.ensure("fleet")                 # loading the kernels is no part of the idle time
    with client(tmp_path, fleet_idle_s=3.0) as c:
        planners = c.app.state.svc.resources.fleets.planners
        _map(c, "room", ROOM)
        robots = _robots([(0, 0, 0)], ["a"])
        fid = c.post("/v1/fleets", json={"map_id": "room", "robots": robots}
                     ).json()["fleet_id"]
        assert c.post(f"/v1/fleets/{fid}/step", json={"step": 0, "robots": robots}
                      ).status_code == 200
        assert planners.held() == 1
        time.sleep(3.5)
        assert_error(c.get(f"/v1/fleets/{fid}"), 404, "UNKNOWN_FLEET")
        assert planners.held() == 0


def run_fleet(c, fid, blocked, states, ids, steps, rng, late=0.2, edit=None):
    """Drive a session: each step some robots (``late`` of them) wait instead of doing
    their first action; every joint move the robots really make is checked. Returns the
    errands finished and the cells robots entered after ``edit`` (step, cells) came in."""
    finished = 0
    entered_after_edit = set()
    for t in range(steps):
        if edit is not None and t == edit[0]:
            edit[1]()
        r = c.post(f"/v1/fleets/{fid}/step", json={"step": t, "robots": _robots(states, ids)})
        assert r.status_code == 200, r.text
        body = r.json()
        finished += len(body["finished"])
        acts = [row["actions"][0] for row in body["robots"]]
        wait = "wait" if acts[0] in OMNI else "W"
        done = [wait if rng.random() < late else a for a in acts]
        after = [do(s, a) for s, a in zip(states, done)]
        problems = collisions(states, after, blocked)
        assert not problems, (t, problems)
        if edit is not None and t >= edit[0]:
            entered_after_edit |= {(a[0], a[1]) for a in after}
        states = after
    return finished, entered_after_edit, states


@pytest.mark.parametrize("model", ["rotation", "omni"])
def test_robots_that_run_late_never_collide(tmp_path, model):
    """A third of the fleet's commands are not done on random steps: the commands the
    others do never collide (the test's own rules), and errands still get done."""
    rng = np.random.default_rng(7)
    with client(tmp_path) as c:
        blocked = _map(c, "room", ROOM)
        free = np.argwhere(~blocked)
        pick = free[rng.choice(len(free), 14, replace=False)]
        states = [(int(x), int(y), int(rng.integers(0, 4))) for y, x in pick]
        ids = [f"r{i}" for i in range(len(states))]
        fid = c.post("/v1/fleets", json={"map_id": "room", "model": model, "step_ms": 30,
                                         "robots": _robots(states, ids)}).json()["fleet_id"]
        spots = free[rng.choice(len(free), 60)]
        r = c.post(f"/v1/fleets/{fid}/errands", json={"errands": [
            {"id": f"e{k}", "cells": [{"x": int(x), "y": int(y)}]}
            for k, (y, x) in enumerate(spots)]})
        assert len(r.json()["accepted"]) == 60
        finished, _, _ = run_fleet(c, fid, blocked, states, ids, 80, rng, late=0.3)
        assert finished >= 5
        info = c.get(f"/v1/fleets/{fid}").json()
        assert info["counts"]["done"] == finished and info["step"] == 80


def test_a_map_edit_is_taken_in_at_the_next_step(tmp_path):
    """Blocking a column mid-session: from the next step no robot enters it, and the
    errand behind it fails with the reason."""
    rng = np.random.default_rng(3)
    rows = ["....#....", "....#....", ".........", "....#....", "....#...."]
    rows = [r.replace("#", "@") for r in rows]
    with client(tmp_path) as c:
        blocked = _map(c, "hall", rows)
        states = [(0, 0, 0), (0, 4, 0), (1, 2, 0)]
        ids = ["a", "b", "c"]
        fid = c.post("/v1/fleets", json={"map_id": "hall", "step_ms": 30,
                                         "robots": _robots(states, ids)}).json()["fleet_id"]
        c.post(f"/v1/fleets/{fid}/errands", json={"errands": [
            {"id": "far", "cells": [{"x": 8, "y": 2}]}]})
        wall = [{"op": "block", "rect": {"x0": 4, "y0": 2, "x1": 4, "y1": 2}}]
        now_blocked = blocked.copy()
        now_blocked[2, 4] = True

        def edit():
            assert c.patch("/v1/maps/hall", json={"operations": wall}).status_code == 200

        _, entered, _ = run_fleet(c, fid, blocked, states, ids, 3, rng, late=0.0,
                                  edit=(1, edit))
        assert (4, 2) not in entered
        errands = {e["id"]: e for e in c.get(f"/v1/fleets/{fid}/errands").json()["errands"]}
        assert errands["far"]["status"] == "failed" and "map edit" in errands["far"]["reason"]
        info = c.get(f"/v1/fleets/{fid}").json()
        assert info["map_version"] == "hall@2"
        states = [(r["cell"]["x"], r["cell"]["y"], r["heading"]) for r in info["robots"]]
        for t in range(3, 9):             # the stored states: the robots did not move
            r = c.post(f"/v1/fleets/{fid}/step", json={"step": t,
                                                       "robots": _robots(states, ids)})
            assert r.status_code == 200, r.text
            after = [do(s, row["actions"][0]) for s, row in zip(states, r.json()["robots"])]
            assert not collisions(states, after, now_blocked), t
            states = after


def test_a_robot_on_a_cell_an_edit_blocks_drives_out(tmp_path):
    """An edit blocks the block of cells a robot stands in: the session is not stuck, the
    robot gets out by its errand, no robot ever enters a blocked cell, and once out it
    never goes back."""
    with client(tmp_path) as c:
        blocked = _map(c, "yard", ["........", "........", "........", "........"])
        states = [(3, 1, 0), (0, 3, 0), (7, 0, 2)]
        ids = ["a", "b", "c"]
        fid = c.post("/v1/fleets", json={"map_id": "yard", "step_ms": 30,
                                         "robots": _robots(states, ids)}).json()["fleet_id"]
        c.post(f"/v1/fleets/{fid}/errands", json={"errands": [
            {"id": "out", "cells": [{"x": 7, "y": 3}], "robot": "a"},
            {"id": "in", "cells": [{"x": 3, "y": 2}], "robot": "b"}]})
        assert c.patch("/v1/maps/yard", json={"operations": [
            {"op": "block", "rect": {"x0": 2, "y0": 1, "x1": 4, "y1": 2}}]}).status_code == 200
        now_blocked = blocked.copy()
        now_blocked[1:3, 2:5] = True
        left = None
        for t in range(30):
            r = c.post(f"/v1/fleets/{fid}/step", json={"step": t, "robots": _robots(states, ids)})
            assert r.status_code == 200, r.text
            acts = [row["actions"][0] for row in r.json()["robots"]]
            after = [do(s, a) for s, a in zip(states, acts)]
            entered = [i for i, (s, a) in enumerate(zip(states, after))
                       if (s[0], s[1]) != (a[0], a[1]) and now_blocked[a[1], a[0]]]
            assert not entered, (t, entered)
            assert not collisions(states, after, np.zeros_like(now_blocked)), t
            if left is None and not now_blocked[after[0][1], after[0][0]]:
                left = t
            if left is not None:
                assert not now_blocked[after[0][1], after[0][0]]
            states = after
        assert left is not None and left < 10
        errands = {e["id"]: e for e in c.get(f"/v1/fleets/{fid}/errands").json()["errands"]}
        assert errands["in"]["status"] == "failed" and errands["out"]["status"] == "done"


def test_errands_behind_a_busy_cell_do_not_crowd_out_the_others(tmp_path, monkeypatch):
    """One robot at a time is bound for a cell: errands at a cell another robot is going
    to wait, and the errands a step chooses among are taken from the others (here more
    such waiting errands than a step looks at come first)."""
    from planner_core.fleet import errands
    monkeypatch.setattr(errands, "MAX_CHOICE", 3)
    with client(tmp_path) as c:
        _map(c, "room", ROOM)
        fid = c.post("/v1/fleets", json={"map_id": "room", "step_ms": 200, "robots":
                                         _robots([(0, 0, 0), (11, 5, 2)], ["a", "b"])}
                     ).json()["fleet_id"]
        dock = [{"id": f"dock-{k}", "cells": [{"x": 1, "y": 0}]} for k in range(6)]
        far = [{"id": "far", "cells": [{"x": 10, "y": 5}]}]
        assert len(c.post(f"/v1/fleets/{fid}/errands", json={"errands": dock + far}
                          ).json()["accepted"]) == 7
        r = c.post(f"/v1/fleets/{fid}/step", json={"step": 0, "robots": _robots(
            [(0, 0, 0), (11, 5, 2)], ["a", "b"])})
        assert r.status_code == 200, r.text
        assert sorted((x["errand"], x["robot"]) for x in r.json()["assigned"]) == \
            [("dock-0", "a"), ("far", "b")]
