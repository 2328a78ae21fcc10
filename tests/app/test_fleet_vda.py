"""VDA 5050 in fleet sessions: every step's order updates valid against the official 2.0.0
and 2.1.0 order schemas, their ids counting up and stitching at the base, robots that drive
only what is released and report VDA 5050 ``state`` messages (valid against the official
state schema), late on random steps, never colliding; and a state message the schema
refuses is refused.

The robots are the test's own: they read the orders' nodes (metres and theta) back into
cells and headings, and move one released node per step, or not at all when late."""
import copy
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from tests.helpers.api import assert_error, client

VDA = Path(__file__).resolve().parents[3] / "shared" / "vda5050"
RES = 0.5
ROOM = ["............", "..@@....@@..", "............", "..@@....@@..", "............",
        "............"]
jsonschema = pytest.importorskip("jsonschema")


def schema(kind: str, version: str):
    """An official schema (state 2.0.0 has trailing commas, which JSON does not allow:
    they are dropped before parsing)."""
    text = (VDA / f"{kind}-{version}.schema.json").read_text()
    return jsonschema.Draft202012Validator(json.loads(re.sub(r",(\s*[\]}])", r"\1", text)))


class Agv:
    """A robot that does what its VDA 5050 orders release, one node per step, and checks
    what it is sent: header and update ids up by one, updates stitched at the last base
    node, new orders only from where it stands."""

    def __init__(self, serial: str, x: int, y: int, h: int, rotation: bool):
        self.serial, self.cell, self.h, self.rotation = serial, (x, y), h, rotation
        self.order = None                  # the last order (update) taken
        self.seq = 0                       # sequenceId of the node it is on
        self.node_id = ""
        self.renewed = 0

    def place(self, node):
        p = node["nodePosition"]
        x = round(p["x"] / RES - 0.5)
        y = round(len(ROOM) - p["y"] / RES - 0.5)
        h = round(-p["theta"] / (math.pi / 2)) % 4 if "theta" in p else self.h
        return (x, y), h

    def take(self, msg, version):
        errors = list(VALIDATORS[version].iter_errors(msg))
        assert not errors, errors[0].message
        assert msg["serialNumber"] == self.serial
        last = self.order
        if last is not None:
            assert msg["headerId"] == last["headerId"] + 1
        first = msg["nodes"][0]
        if last is not None and msg["orderId"] == last["orderId"]:
            assert msg["orderUpdateId"] == last["orderUpdateId"] + 1
            base = max((n for n in last["nodes"] if n["released"]),
                       key=lambda n: n["sequenceId"])
            assert (first["nodeId"], first["sequenceId"]) == (base["nodeId"],
                                                             base["sequenceId"])
        else:                              # a new order: where the robot stands, idle
            assert msg["orderUpdateId"] == 0
            assert self.place(first) == (self.cell, self.h) and not self.ahead()
            self.seq, self.node_id = first["sequenceId"], first["nodeId"]
            self.renewed += last is not None
        seqs = [n["sequenceId"] for n in msg["nodes"]]
        assert seqs == list(range(seqs[0], seqs[0] + 2 * len(seqs), 2))
        assert [e["sequenceId"] for e in msg["edges"]] == [s + 1 for s in seqs[:-1]]
        released = [n["released"] for n in msg["nodes"]]
        assert released == sorted(released, reverse=True) and released[0]
        self.order = msg

    def ahead(self):
        """The next released node of its order, None when it is at its base's end."""
        for n in self.order["nodes"] if self.order else ():
            if n["sequenceId"] == self.seq + 2 and n["released"]:
                return n
        return None

    def drive(self, late: bool):
        nxt = self.ahead()
        if nxt is not None and not late:
            self.cell, self.h = self.place(nxt)
            self.seq, self.node_id = nxt["sequenceId"], nxt["nodeId"]

    def state(self, t: int, position: bool = True) -> dict:
        """Its state message; without ``position`` no ``agvPosition`` (optional in the
        schema): the session must place it by its last node alone."""
        o = self.order or {}
        msg = {
            "headerId": t, "timestamp": "2026-12-18T10:00:00.00Z", "version": "2.0.0",
            "manufacturer": "acme", "serialNumber": self.serial,
            "orderId": o.get("orderId", ""), "orderUpdateId": o.get("orderUpdateId", 0),
            "lastNodeId": self.node_id, "lastNodeSequenceId": self.seq,
            "nodeStates": [{"nodeId": n["nodeId"], "sequenceId": n["sequenceId"],
                            "released": n["released"]} for n in o.get("nodes", ())
                           if n["sequenceId"] > self.seq],
            "edgeStates": [{"edgeId": e["edgeId"], "sequenceId": e["sequenceId"],
                            "released": e["released"]} for e in o.get("edges", ())
                           if e["sequenceId"] > self.seq],
            "agvPosition": {"x": (self.cell[0] + 0.5) * RES,
                            "y": (len(ROOM) - self.cell[1] - 0.5) * RES,
                            "theta": -self.h * math.pi / 2, "mapId": "room",
                            "positionInitialized": True},
            "driving": self.ahead() is not None, "actionStates": [],
            "batteryState": {"batteryCharge": 80.0, "charging": False},
            "operatingMode": "AUTOMATIC", "errors": [],
            "safetyState": {"eStop": "NONE", "fieldViolation": False}}
        if not position:
            del msg["agvPosition"]
        return msg


VALIDATORS = {v: schema("order", v) for v in ("2.0.0", "2.1.0")}


def drive_checked(agvs, blocked, rng, t):
    """Every robot drives its next released node unless late (a third of the time): no
    two then share a cell, none is on an obstacle, and none entered a cell another stood
    on."""
    start = {a.cell: a.serial for a in agvs}
    for a in agvs:
        a.drive(late=rng.random() < 0.3)
    cells = [a.cell for a in agvs]
    assert len(set(cells)) == len(cells), (t, cells)
    for a in agvs:
        x, y = a.cell
        assert not blocked[y, x]
        assert start.get(a.cell, a.serial) == a.serial, (t, a.serial, a.cell)


def _session(c, model, version, n, rng, **options):
    r = c.put("/v1/maps/room", json={"map": {"format": "rows", "rows": ROOM,
                                             "resolution": RES}})
    assert r.status_code in (200, 201), r.text
    blocked = np.array([[ch == "@" for ch in row] for row in ROOM])
    free = np.argwhere(~blocked)
    pick = free[rng.choice(len(free), n, replace=False)]
    agvs = [Agv(f"r{i}", int(x), int(y), int(rng.integers(0, 4)), model == "rotation")
            for i, (y, x) in enumerate(pick)]
    r = c.post("/v1/fleets", json={
        "map_id": "room", "model": model, "step_ms": 30,
        "vda5050": {"manufacturer": "acme", "version": version},
        "robots": [{"id": a.serial, "cell": {"x": a.cell[0], "y": a.cell[1]},
                    "heading": a.h} for a in agvs], **options})
    assert r.status_code == 201, r.text
    fid = r.json()["fleet_id"]
    spots = free[rng.choice(len(free), 60)]
    r = c.post(f"/v1/fleets/{fid}/errands", json={"errands": [
        {"id": f"e{k}", "cells": [{"x": int(x), "y": int(y)}]}
        for k, (y, x) in enumerate(spots)]})
    assert len(r.json()["accepted"]) == 60
    return fid, agvs, blocked


@pytest.mark.parametrize("model,version", [("rotation", "2.0.0"), ("omni", "2.1.0")])
def test_robots_driving_released_nodes_late_never_collide(tmp_path, model, version):
    """Fourteen robots, each late on a third of the steps, report VDA 5050 states and
    drive what their order updates release: no two ever share a cell or enter one another
    stands on, every update is valid and stitched, and errands get done."""
    rng = np.random.default_rng(11)
    state_schema = schema("state", "2.0.0")
    with client(tmp_path) as c:
        fid, agvs, blocked = _session(c, model, version, 14, rng)
        finished = held = 0
        for t in range(80):
            # rotation: after the first, states name the last node only (no agvPosition)
            states = [a.state(t, position=model == "omni" or t == 0) for a in agvs]
            for s in states:
                assert not list(state_schema.iter_errors(s))
            r = c.post(f"/v1/fleets/{fid}/step", json={"step": t, "states": states})
            assert r.status_code == 200, r.text
            body = r.json()
            finished += len(body["finished"])
            orders = {o["robot"]: o["order"] for o in body["orders"]}
            assert set(orders) == {a.serial for a in agvs}
            for a, row in zip(agvs, body["robots"]):
                before = a.ahead()          # late last step: still released, not reached
                a.take(orders[a.serial], version)
                after = a.ahead()
                if before is not None:
                    assert (after["nodeId"], after["sequenceId"]) == (
                        before["nodeId"], before["sequenceId"])
                    held += 1
                assert row["actions"][0] not in ("W", "wait") or a.ahead() is None
            drive_checked(agvs, blocked, rng, t)
        assert finished >= 5 and held >= 20
        assert sum(a.renewed for a in agvs) == 0


@pytest.mark.parametrize("model,version", [("rotation", "2.0.0"), ("omni", "2.1.0")])
def test_a_following_session_releases_by_dependencies(tmp_path, model, version):
    """A following session: a step every 3 ticks, robots that drive a released node a
    tick, late on a third of the ticks: no two ever share a cell or enter one another
    stood on, every update is valid and stitched, bases reach several nodes ahead, and
    errands get done."""
    rng = np.random.default_rng(3)
    with client(tmp_path) as c:
        fid, agvs, blocked = _session(c, model, version, 14, rng, follow=True, window=3)
        finished = longest = 0
        for t in range(50):
            r = c.post(f"/v1/fleets/{fid}/step", json={
                "step": t, "states": [a.state(t, position=t == 0) for a in agvs]})
            assert r.status_code == 200, r.text
            body = r.json()
            finished += len(body["finished"])
            for o, a in zip(body["orders"], agvs):
                a.take(o["order"], version)
                base = max(n["sequenceId"] for n in a.order["nodes"] if n["released"])
                longest = max(longest, (base - a.seq) // 2)
            for _ in range(3):
                drive_checked(agvs, blocked, rng, t)
        assert finished >= 5 and longest >= 2
        assert sum(a.renewed for a in agvs) == 0


def test_a_robot_moved_by_hand_gets_a_new_order(tmp_path):
    """A robot reported off its order's route gets a new order (number + 1, update 0)
    from where it stands; the others' orders go on."""
    rng = np.random.default_rng(5)
    with client(tmp_path) as c:
        fid, agvs, blocked = _session(c, "rotation", "2.0.0", 4, rng)
        for t in range(3):
            body = c.post(f"/v1/fleets/{fid}/step", json={
                "step": t, "states": [a.state(t) for a in agvs]}).json()
            orders = {o["robot"]: o["order"] for o in body["orders"]}
            for a in agvs:
                a.take(orders[a.serial], "2.0.0")
                a.drive(late=t == 2 and a is agvs[0])
        a = agvs[0]
        taken = {b.cell for b in agvs}
        if a.ahead() is not None:          # not to the node it was released to
            taken.add(a.place(a.ahead())[0])
        x, y = a.cell
        moved = next((x + dx, y + dy) for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))
                     if 0 <= x + dx < 12 and 0 <= y + dy < 6 and not blocked[y + dy, x + dx]
                     and (x + dx, y + dy) not in taken)
        a.cell, a.order = moved, None      # carried off: it dropped its order
        states = [b.state(3) for b in agvs]
        body = c.post(f"/v1/fleets/{fid}/step", json={"step": 3, "states": states}).json()
        orders = {o["robot"]: o["order"] for o in body["orders"]}
        new = orders[a.serial]
        assert new["orderId"].endswith("-r0-1") and new["orderUpdateId"] == 0
        assert a.place(new["nodes"][0])[0] == moved
        for b in agvs[1:]:
            assert orders[b.serial]["orderId"].endswith(f"-{b.serial}-0")
            b.take(orders[b.serial], "2.0.0")


def test_state_messages_are_refused_exactly_when_the_schema_refuses_them(tmp_path):
    """Each mutation of a valid state message is refused (422 INVALID_REQUEST) exactly
    when the official 2.0.0 state schema refuses it; the ones it takes reach the step
    (here one ahead of the session: STEP_CONFLICT)."""
    rng = np.random.default_rng(2)
    oracle = schema("state", "2.0.0")
    with client(tmp_path) as c:
        fid, agvs, _ = _session(c, "omni", "2.0.0", 2, rng)
        good = agvs[0].state(0)
        assert not list(oracle.iter_errors(good))

        def mutations():
            for key in list(good):
                m = copy.deepcopy(good)
                del m[key]
                yield m
                for wrong in ("x", 7, 2.5, True, None, [], {}):
                    m = copy.deepcopy(good)
                    m[key] = wrong
                    yield m
            for path, wrong in ((("agvPosition", "x"), "1"), (("agvPosition", "mapId"), 3),
                                (("agvPosition", "positionInitialized"), "yes"),
                                (("batteryState", "charging"), 0),
                                (("batteryState", "batteryCharge"), "80"),
                                (("safetyState", "eStop"), "ALL"),
                                (("safetyState", "fieldViolation"), None),
                                (("headerId",), 4.0), (("zoneSetId",), "z1"),
                                (("paused",), None), (("velocity",), {"vx": "1"}),
                                (("maps",), [{"mapId": "m"}])):
                m = copy.deepcopy(good)
                *outer, last = path
                at = m
                for k in outer:
                    at = at[k]
                at[last] = wrong
                yield m
            for item, key in (({"actionId": "a", "actionStatus": "DONE"}, "actionStates"),
                              ({"actionId": "a", "actionStatus": "RUNNING"}, "actionStates"),
                              ({"errorType": "x", "errorLevel": "ERROR"}, "errors"),
                              ({"errorType": "x", "errorLevel": "FATAL"}, "errors"),
                              ({"nodeId": "n", "sequenceId": 2}, "nodeStates"),
                              ({"edgeId": "e", "sequenceId": 1, "released": 1}, "edgeStates")):
                m = copy.deepcopy(good)
                m[key] = [item]
                yield m

        checked = refused = 0
        for m in mutations():
            valid = not list(oracle.iter_errors(m))
            r = c.post(f"/v1/fleets/{fid}/step", json={"step": 5, "states": [
                m, agvs[1].state(0)]})
            if valid:
                assert_error(r, 409, "STEP_CONFLICT")
            else:
                assert_error(r, 422, "INVALID_REQUEST")
                refused += 1
            checked += 1
        assert checked > 100 and 0 < refused < checked


def test_vda_orders_need_a_metric_map(tmp_path):
    with client(tmp_path) as c:
        c.put("/v1/maps/plain", json={"map": {"format": "rows", "rows": ROOM}})
        r = c.post("/v1/fleets", json={"map_id": "plain", "vda5050": {"manufacturer": "a"},
                                       "robots": [{"id": "a", "cell": {"x": 0, "y": 0}}]})
        assert_error(r, 422, "INVALID_REQUEST")
        assert "resolution" in r.json()["error"]["message"]


def test_a_robots_header_ids_never_repeat_or_go_back_across_every_route(tmp_path, monkeypatch):
    """One robot's VDA 5050 headerIds over a plan, a fleet plan, an order update, a
    fleet session's steps (and its retry), a second session after the first ends, and
    plans again: one sequence, never repeating, never going back. (A short block here,
    so that a session also takes a new one mid-way.)"""
    from planner_core.fleet import session_orders
    monkeypatch.setattr(session_orders, "HEADER_BLOCK", 3)
    vda = {"manufacturer": "acme", "serialNumber": "amr-1", "orderId": "o-1"}
    seen: list[tuple[str, int]] = []
    with client(tmp_path) as c:
        assert c.put("/v1/maps/room", json={"map": {"format": "rows", "rows": ROOM,
                                                    "resolution": RES}}).status_code in (200, 201)

        def plan():
            r = c.post("/v1/plan", json={"map_id": "room", "start": {"x": 0, "y": 0},
                                         "goal": {"x": 11, "y": 5}, "output": "vda5050",
                                         "vda5050": vda})
            assert r.status_code == 200, r.text
            seen.append(("plan", r.json()["vda5050"]["order"]["headerId"]))

        def session(steps):
            robots = [{"id": "amr-1", "cell": {"x": 0, "y": 0}},
                      {"id": "amr-2", "cell": {"x": 11, "y": 5}}]
            fid = c.post("/v1/fleets", json={"map_id": "room", "robots": robots,
                                             "vda5050": {"manufacturer": "acme"}}
                         ).json()["fleet_id"]
            for t in range(steps):
                body = {"step": t, "robots": robots}
                r = c.post(f"/v1/fleets/{fid}/step", json=body)
                assert r.status_code == 200, r.text
                order = next(o["order"] for o in r.json()["orders"] if o["robot"] == "amr-1")
                seen.append((f"step {t}", order["headerId"]))
                assert c.post(f"/v1/fleets/{fid}/step", json=body).json() == r.json()
            assert c.delete(f"/v1/fleets/{fid}").status_code == 204

        plan()
        plan()
        r = c.post("/v1/fleet/plan", json={
            "map_id": "room", "output": "vda5050", "vda5050": {"manufacturer": "acme",
                                                               "orderId": "w-1"},
            "robots": [{"id": "amr-1", "start": {"x": 0, "y": 0}, "goal": {"x": 11, "y": 5}},
                       {"id": "amr-2", "start": {"x": 11, "y": 0}, "goal": {"x": 0, "y": 5}}],
            "options": {"time_limit_ms": 300}})
        assert r.status_code == 200, r.text
        mine = next(o for o in r.json()["vda5050"]["orders"] if o["robot"] == "amr-1")
        seen.append(("fleet plan", mine["order"]["headerId"]))
        u = c.post("/v1/fleet/order-update", json={"order": mine["order"], "hold": mine["hold"],
                                                   "progress": {"amr-2": 10 ** 6}})
        assert u.status_code == 200, u.text
        if u.json()["order"] is not None:
            seen.append(("order update", u.json()["order"]["headerId"]))
        session(7)                      # 3 blocks of 3
        plan()
        session(2)
        plan()
    ids = [h for _, h in seen]
    assert all(a < b for a, b in zip(ids, ids[1:])), seen
