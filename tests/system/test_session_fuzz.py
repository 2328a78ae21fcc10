"""Stateful fuzzing of the fleet sessions, their errands and VDA 5050 states, and the order
updates, on a real server over a real Redis (issue 35): hypothesis drives sequences of
sessions made, stepped (the robots waiting or driving their plan, a step retried, stale,
ahead, retried with other observations, robots that jump, share a cell or go missing,
malformed bodies), errands added, orders updated from a step's answer (as sent, and
mutated), following sessions' progress calls (the robots told GO doing their action,
retried, over-reported, unknown robots, malformed bodies), sessions read, streamed and
deleted. Throughout: never a 5xx, every error in the
design's body, each protocol answer the one the API documents, and the step counter of
every session the one its accepted steps made; meanwhile no callback of the server's
event loop computes for more than ``LOOP_CPU_MS`` and ``/healthz`` always answers."""
from __future__ import annotations

import copy
import random
import signal
import threading
import time

import httpx
import pytest
from hypothesis import HealthCheck, Phase, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, precondition, rule

from tests.app.test_fleet_sessions import do        # a robot's move, by the test's rules
from tests.helpers.loopwatch import slowest
from tests.helpers.probes import LivenessProcess
from tests.helpers.redis_server import running_redis
from tests.helpers.server import running_server

pytestmark = pytest.mark.slow
LOOP_CPU_MS = 100
ROWS = ["." * 16] * 3 + ["..@@@@....@@@@.."] + ["." * 16] * 4 + ["....@@@@@@@@...."] + \
       ["." * 16] * 3
FREE = [(x, y) for y, row in enumerate(ROWS) for x, ch in enumerate(row) if ch == "."]
BASE: dict[str, str] = {}
#: (method, route, status) -> how many were sent, over the whole run
SENT: dict[tuple[str, str, int], int] = {}


def observations(ids, states):
    return [{"id": i, "cell": {"x": x, "y": y}, "heading": h} for i, (x, y, h) in
            zip(ids, states)]


def mutated(value, rng: random.Random):
    """``value`` with one part of it broken: a key dropped, a value of another type."""
    out = copy.deepcopy(value)
    holders = [out]
    at = out
    while isinstance(at, (dict, list)) and at:
        keys = list(at) if isinstance(at, dict) else list(range(len(at)))
        k = rng.choice(keys)
        if rng.random() < 0.4 or not isinstance(at[k], (dict, list)) or not at[k]:
            if isinstance(at, dict) and rng.random() < 0.3:
                del at[k]
            else:
                at[k] = rng.choice(["1", True, None, -1, 10 ** 12, [1, 2, 3], {}, "x" * 50])
            return out
        holders.append(at[k])
        at = at[k]
    return out


class Sessions(RuleBasedStateMachine):
    def __init__(self):
        super().__init__()
        self.c = httpx.Client(base_url=BASE["url"], timeout=60)
        #: fid -> {"ids", "states", "model", "vda", "next", "last" (body, answer)}
        self.fleets: dict[str, dict] = {}

    def teardown(self):
        for fid in self.fleets:
            self.c.delete(f"/v1/fleets/{fid}")
        self.c.close()

    def send(self, method, url, body=None, expect=None):
        r = self.c.request(method, url, json=body)
        assert r.status_code < 500 or r.json()["error"]["code"] == "OVERLOADED", \
            (method, url, r.status_code, r.text[:400])
        if r.status_code >= 400:
            err = r.json()["error"]
            assert isinstance(err["code"], str) and isinstance(err["details"], dict), r.text
        route = url.split("?")[0].replace(next(iter(self.fleets), "-"), "{id}")
        key = (method, "/".join("{id}" if len(p) == 16 else p for p in route.split("/")),
               r.status_code)
        SENT[key] = SENT.get(key, 0) + 1
        if expect is not None:
            code = r.json()["error"]["code"] if r.status_code >= 400 else r.status_code
            assert code in expect, (method, url, expect, r.status_code, r.text[:400])
        return r

    def pick(self, k: int) -> tuple[str, dict]:
        fid = sorted(self.fleets)[k % len(self.fleets)]
        return fid, self.fleets[fid]

    @precondition(lambda self: len(self.fleets) < 6)
    @rule(n=st.integers(1, 8), model=st.sampled_from(["omni", "rotation"]),
          kind=st.sampled_from(["lockstep", "vda", "follow", "follow", "follow_vda"]),
          seed=st.integers(0, 1 << 16))
    def create(self, n, model, kind, seed):
        rng = random.Random(seed)
        cells = rng.sample(FREE, n)
        ids = [f"r{seed}-{i}" for i in range(n)]
        body = {"map_id": "yard", "model": model, "step_ms": 200, "robots": [
            {"id": i, "cell": {"x": x, "y": y}, "heading": rng.randrange(4)}
            for i, (x, y) in zip(ids, cells)]}
        if kind in ("vda", "follow_vda"):
            body["vda5050"] = {"manufacturer": "acme"}
        if kind in ("follow", "follow_vda"):
            body["follow"] = True
        r = self.send("post", "/v1/fleets", body, expect={201, "OVERLOADED"})
        if r.status_code == 201:
            states = [(b["cell"]["x"], b["cell"]["y"], b["heading"]) for b in body["robots"]]
            self.fleets[r.json()["fleet_id"]] = {
                "ids": ids, "states": states, "model": model,
                "vda": kind in ("vda", "follow_vda"),
                "follow": kind in ("follow", "follow_vda"), "next": 0, "last": None,
                "done": {i: 0 for i in ids}, "go": None}

    @precondition(lambda self: self.fleets)
    @rule(k=st.integers(0, 99), kind=st.sampled_from(
        ["wait", "drive", "drive", "drive", "drive", "retry", "changed", "stale", "ahead",
         "jump", "share", "missing", "malformed", "states", "states", "errands", "get",
         "list", "events", "delete"]), seed=st.integers(0, 1 << 16))
    def act(self, k, kind, seed):
        """One thing done to a session: a step of some kind, errands, a read."""
        if kind in ("errands", "get", "list", "events", "delete"):
            return self.errands(k, seed) if kind == "errands" else self.read(k, kind)
        self.step(k, kind, seed)

    def step(self, k, kind, seed):
        fid, f = self.pick(k)
        if f["follow"]:
            return self.step_following(fid, f, kind, random.Random(seed))
        rng, url, t = random.Random(seed), f"/v1/fleets/{fid}/step", f["next"]
        ids, states = f["ids"], list(f["states"])
        if kind == "drive" and f["last"] is not None:
            acts = {r["id"]: r["actions"][0] for r in f["last"][1]["robots"]}
            states = [do(s, acts[i]) for i, s in zip(ids, states)]
        body = {"step": t, "budget_ms": 150, "robots": observations(ids, states)}
        if kind in ("retry", "changed"):
            if f["last"] is None:
                return
            body = copy.deepcopy(f["last"][0])
            if kind == "changed" and "robots" in body:
                body["robots"][0]["heading"] = (body["robots"][0]["heading"] + 1) % 4
            elif kind == "changed":
                body["states"][0]["timestamp"] = "2026-12-22T11:00:00.00Z"
            r = self.send("post", url, body, expect={200, "STEP_CONFLICT"})
            if kind == "retry":
                assert r.status_code == 200 and r.json() == f["last"][1], r.text[:300]
            else:
                assert r.json()["error"]["details"]["reason"] == "changed", r.text
            return
        if kind in ("stale", "ahead"):
            body["step"] = t - 2 if kind == "stale" else t + 3
            if body["step"] < 0:
                return
            r = self.send("post", url, body, expect={"STEP_CONFLICT", "INVALID_REQUEST"})
            return
        if kind in ("jump", "share", "missing") and len(ids) > 1:
            if kind == "jump":
                x, y, h = states[0]
                far = max(FREE, key=lambda c: abs(c[0] - x) + abs(c[1] - y))
                body["robots"][0]["cell"] = {"x": far[0], "y": far[1]}
            elif kind == "share":
                body["robots"][1]["cell"] = dict(body["robots"][0]["cell"])
            else:
                body["robots"].pop()
            self.send("post", url, body, expect={"OBSERVATION_CONFLICT"})
            return
        if kind == "malformed":
            body = mutated(body, rng)
            r = self.send("post", url, body,
                          expect={200, "INVALID_REQUEST", "OBSERVATION_CONFLICT",
                                  "STEP_CONFLICT", "PAYLOAD_TOO_LARGE"})
            if r.status_code == 200:    # the mutation left a valid step: what it observed
                seen = self.send("get", f"/v1/fleets/{fid}", expect={200}).json()["robots"]
                self.stepped(fid, body, r.json(), [(o["cell"]["x"], o["cell"]["y"],
                                                    o["heading"]) for o in seen])
            return
        if kind == "states":
            if not f["vda"] or f["last"] is None:
                return
            body = {"step": t, "budget_ms": 150, "states": [self.state(f, i, rng)
                                                            for i in range(len(ids))]}
            r = self.send("post", url, body, expect={200, "INVALID_REQUEST",
                                                     "OBSERVATION_CONFLICT"})
            if r.status_code == 200:
                self.stepped(fid, body, r.json(), f["states"])
            return
        r = self.send("post", url, body, expect={200})
        self.stepped(fid, body, r.json(), states)

    def step_following(self, fid, f, kind, rng):
        """A step of a following session: its robots are not observed (the executor knows
        where they are), or observed far from their staged actions (``jump``)."""
        url, t = f"/v1/fleets/{fid}/step", f["next"]
        body = {"step": t, "budget_ms": 150}
        if kind in ("retry", "changed"):
            if f["last"] is None:
                return
            r = self.send("post", url, f["last"][0], expect={200})
            assert r.json() == f["last"][1], r.text[:300]
            return
        if kind in ("stale", "ahead"):
            body["step"] = t - 2 if kind == "stale" else t + 3
            if body["step"] >= 0:
                self.send("post", url, body, expect={"STEP_CONFLICT"})
            return
        if kind in ("jump", "share", "missing"):
            x, y, _ = f["states"][0]
            far = max(FREE, key=lambda c: abs(c[0] - x) + abs(c[1] - y))
            seen = observations(f["ids"], f["states"])
            seen[0]["cell"] = {"x": far[0], "y": far[1]}
            self.send("post", url, {**body, "robots": seen}, expect={"OBSERVATION_CONFLICT"})
            return
        if kind == "malformed":
            body = mutated({**body, "robots": observations(f["ids"], f["states"])}, rng)
            r = self.send("post", url, body, expect={200, "INVALID_REQUEST",
                                                     "OBSERVATION_CONFLICT", "STEP_CONFLICT"})
            if r.status_code == 200:
                self.stepped(fid, body, r.json(), f["states"])
            return
        if kind == "states" and f["vda"] and f["last"] is not None:
            # each robot at its base's end (it drove what was released), at random broken
            body["states"] = [self.state(f, i, rng) for i in range(len(f["ids"]))]
            r = self.send("post", url, body, expect={200, "INVALID_REQUEST",
                                                     "OBSERVATION_CONFLICT"})
            if r.status_code == 200:
                self.stepped(fid, body, r.json(), f["states"])
                go = self.send("post", f"/v1/fleets/{fid}/progress", {}, expect={200}).json()
                f["done"] = {row["id"]: row["done"] for row in go["robots"]}
                assert all(d >= 0 for d in f["done"].values()), go
                f["go"] = go                # the states moved its counts
            return
        if kind in ("states", "drive"):     # the robots told GO did their action first
            self.progress_call(fid, f, "report", rng)
        r = self.send("post", url, body, expect={200})
        answer = r.json()
        assert all(a["first"] <= f["done"][a["id"]] for a in answer["robots"]), answer
        self.stepped(fid, body, answer, f["states"])

    @precondition(lambda self: self.fleets)
    @rule(k=st.integers(0, 99), kind=st.sampled_from(
        ["report", "report", "report", "again", "over", "unknown", "malformed"]),
          seed=st.integers(0, 1 << 16))
    def progress(self, k, kind, seed):
        fid, f = self.pick(k)
        self.progress_call(fid, f, kind, random.Random(seed))

    def progress_call(self, fid, f, kind, rng):
        """A progress call of some kind; a session without follow refuses every one."""
        url = f"/v1/fleets/{fid}/progress"
        if not f["follow"]:
            self.send("post", url, {}, expect={"INVALID_REQUEST"})
            return
        if kind == "report" and f["go"] is not None:
            for row in f["go"]["robots"]:
                if row["go"] and rng.random() < 0.8:
                    f["done"][row["id"]] = row["done"] + 1
        body = {"robots": [{"id": i, "done": d} for i, d in f["done"].items()]}
        if kind == "over":
            body["robots"][0]["done"] += 10 ** 6
            self.send("post", url, body, expect={"OBSERVATION_CONFLICT"})
            return
        if kind == "unknown":
            body["robots"].append({"id": "nobody", "done": 0})
            self.send("post", url, body, expect={"OBSERVATION_CONFLICT"})
            return
        if kind == "malformed":
            self.send("post", url, mutated(body, rng),
                      expect={200, "INVALID_REQUEST", "OBSERVATION_CONFLICT"})
            f["go"] = None                  # what it did is not known here: ask again
            return
        r = self.send("post", url, body, expect={200})
        go = r.json()
        assert {row["id"]: row["done"] for row in go["robots"]} == f["done"], go
        if kind == "again" and f["go"] is not None and f["go"]["step"] == go["step"]:
            assert go == f["go"], (go, f["go"])  # nothing happened since: the same answer
        f["go"] = go

    def state(self, f, i, rng) -> dict:
        """Robot ``i``'s VDA 5050 state: still at the first node of its last order, and at
        random a field broken."""
        order = next(o["order"] for o in f["last"][1]["orders"] if o["robot"] == f["ids"][i])
        first = order["nodes"][0]
        msg = {"headerId": f["next"], "timestamp": "2026-12-22T10:00:00.00Z",
               "version": "2.0.0", "manufacturer": "acme", "serialNumber": f["ids"][i],
               "orderId": order["orderId"], "orderUpdateId": order["orderUpdateId"],
               "lastNodeId": first["nodeId"], "lastNodeSequenceId": first["sequenceId"],
               "nodeStates": [], "edgeStates": [], "driving": False, "actionStates": [],
               "batteryState": {"batteryCharge": 80.0, "charging": False},
               "operatingMode": "AUTOMATIC", "errors": [],
               "safetyState": {"eStop": "NONE", "fieldViolation": False}}
        return mutated(msg, rng) if rng.random() < 0.3 else msg

    def stepped(self, fid, body, answer, states):
        f = self.fleets[fid]
        assert answer["step"] == f["next"], answer
        f["next"], f["states"], f["last"] = f["next"] + 1, states, (body, answer)
        assert {r["id"] for r in answer["robots"]} == set(f["ids"])
        assert (f["vda"]) == ("orders" in answer and answer["orders"] is not None)

    def errands(self, k, seed):
        fid, _ = self.pick(k)
        rng = random.Random(seed)
        n = rng.randrange(1, 31)
        errands = [{"id": f"e{rng.randrange(40)}", "cells": [
            {"x": rng.randrange(-2, 18), "y": rng.randrange(-2, 14)}
            for _ in range(rng.randrange(1, 4))]} for _ in range(n)]
        r = self.send("post", f"/v1/fleets/{fid}/errands", {"errands": errands},
                      expect={200, "INVALID_REQUEST"})
        if r.status_code == 200:
            a = r.json()
            assert len(a["accepted"]) + len(a["refused"]) == n, a

    # (preconditions depend on what was drawn only, not on the server's answers: hypothesis
    # replays a sequence of draws and needs it to draw the same again)
    @precondition(lambda self: self.fleets)
    @rule(k=st.integers(0, 99), mutate=st.booleans(), seed=st.integers(0, 1 << 16))
    def order_update(self, k, mutate, seed):
        rng = random.Random(seed)
        stepped = [f for f in self.fleets.values() if f["vda"] and f["last"]]
        if not stepped:
            return
        f = stepped[k % len(stepped)]
        order = rng.choice(f["last"][1]["orders"])["order"]
        seqs = [n["sequenceId"] for n in order["nodes"]]
        body = {"order": order, "progress": {i: rng.choice([-1, 0, 2, 4]) for i in f["ids"]},
                "hold": [{"nodeSequenceId": s, "until": [{"serialNumber": rng.choice(f["ids"]),
                                                          "nodeSequenceId": rng.choice(seqs)}]}
                         for s in seqs[1:] if rng.random() < 0.5]}
        if mutate:
            body = mutated(body, rng)
        self.send("post", "/v1/fleet/order-update", body,
                  expect=None if mutate else {200})

    def read(self, k, what):
        fid, f = self.pick(k)
        if what == "get":
            r = self.send("get", f"/v1/fleets/{fid}", expect={200})
            assert r.json()["step"] == f["next"], (r.json()["step"], f["next"])
        elif what == "list":
            self.send("get", f"/v1/fleets/{fid}/errands", expect={200})
        elif what == "events" and f["last"] is not None:
            r = self.send("get", f"/v1/fleets/{fid}/events?limit=1", expect={200})
            assert f"id: {f['next'] - 1}\nevent: step" in r.text, r.text[:200]
        elif what == "delete":
            self.send("delete", f"/v1/fleets/{fid}", expect={204})
            self.send("get", f"/v1/fleets/{fid}", expect={"UNKNOWN_FLEET"})
            del self.fleets[fid]


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("session-fuzz")
    watch = tmp / "callbacks.jsonl"
    with running_redis(tmp / "redis") as redis, \
            running_server(tmp / "data", loop_watch=watch, store_url=redis.url,
                           max_fleets=12) as (base, _), LivenessProcess(base) as live:
        r = httpx.put(base + "/v1/maps/yard", json={"map": {"format": "rows", "rows": ROWS,
                                                            "resolution": 0.5}}, timeout=60)
        assert r.status_code in (200, 201), r.text
        watch.write_text("")
        yield base, live, watch, redis


def test_session_sequences_hold_the_protocol(served):
    base, live, watch, _ = served
    BASE["url"] = base
    Sessions.TestCase.settings = settings(max_examples=25, stateful_step_count=40,
                                          deadline=None, derandomize=True,
                                          phases=[Phase.explicit, Phase.generate], database=None,
                                          suppress_health_check=list(HealthCheck))
    Sessions.TestCase().runTest()
    print(sorted(SENT.items()))
    steps = sum(n for (m, route, status), n in SENT.items() if route.endswith("/step")
                and status == 200)
    refused = {status for (m, route, status) in SENT if route.endswith("/step")}
    assert steps >= 50 and {409, 422} <= refused, SENT
    assert any(route == "/v1/fleet/order-update" and status == 200
               for (m, route, status) in SENT), SENT
    assert {200, 422} <= {status for (m, route, status) in SENT
                          if route.endswith("/progress")}, SENT
    live.collect()
    assert live.failures == 0 and len(live.times) > 20, (live.failures, len(live.times))
    top = slowest(watch)
    assert not top or top[0]["own_ms"] < LOOP_CPU_MS, top


def test_a_frozen_redis_stalls_no_route_and_not_the_loop(served):
    """Redis stopped (SIGSTOP: it accepts and never answers): a plan on a stored map, a
    VDA 5050 plan (its header counter is in Redis), a session's step, read and events, and
    an order update each answer (or are refused STORE_UNAVAILABLE) within the store's
    socket timeout, nothing of it runs on the event loop, and /healthz answers throughout."""
    base, _, watch, redis = served
    c = httpx.Client(base_url=base, timeout=60)
    robots = [{"id": "a", "cell": {"x": 0, "y": 0}}, {"id": "b", "cell": {"x": 5, "y": 0}}]
    fid = c.post("/v1/fleets", json={"map_id": "yard", "robots": robots,
                                     "vda5050": {"manufacturer": "acme"}}).json()["fleet_id"]
    step = c.post(f"/v1/fleets/{fid}/step", json={"step": 0, "robots": robots})
    assert step.status_code == 200, step.text
    order = step.json()["orders"][0]["order"]
    calls = [
        ("post", "/v1/plan", {"map_id": "yard", "start": {"x": 0, "y": 0},
                              "goal": {"x": 15, "y": 13}}),
        ("post", "/v1/plan", {"map_id": "paper-maze-60", "start": {"x": 1, "y": 1},
                              "goal": {"x": 57, "y": 57}}),
        ("post", "/v1/plan", {"map_id": "yard", "start": {"x": 0, "y": 0},
                              "goal": {"x": 15, "y": 13}, "output": "vda5050",
                              "vda5050": {"manufacturer": "acme", "serialNumber": "a",
                                          "orderId": "o1"}}),
        ("post", f"/v1/fleets/{fid}/step", {"step": 1, "robots": robots}),
        ("get", f"/v1/fleets/{fid}", None),
        ("get", f"/v1/fleets/{fid}/events?limit=1", None),
        ("post", "/v1/fleet/order-update", {"order": order, "hold": [], "progress": {}}),
        ("get", "/v1/maps/yard", None),
    ]
    streamed: list[str] = []
    follower = threading.Thread(target=lambda: streamed.append(httpx.get(
        f"{base}/v1/fleets/{fid}/events?limit=2", timeout=120).text))
    follower.start()                 # a stream open across the freeze
    time.sleep(0.5)
    watch.write_text("")
    with LivenessProcess(base) as live:
        redis.proc.send_signal(signal.SIGSTOP)
        try:
            for method, url, body in calls:
                t0 = time.monotonic()
                r = c.request(method, url, json=body)
                took = time.monotonic() - t0
                assert r.status_code < 500 or r.json()["error"]["code"] == "STORE_UNAVAILABLE", \
                    (url, r.status_code, r.text[:300])
                assert took < 15, (url, took)       # the store's timeouts, not a hang
        finally:
            redis.proc.send_signal(signal.SIGCONT)
    assert live.failures == 0 and len(live.times) > 5, (live.errors, len(live.times))
    top = slowest(watch)
    assert not top or top[0]["own_ms"] < LOOP_CPU_MS, top
    again = c.post(f"/v1/fleets/{fid}/step", json={"step": 1, "robots": robots})
    assert again.status_code in (200, 409), again.text      # the store back: it goes on
    follower.join(60)
    assert streamed and "id: 0\nevent: step" in streamed[0] and \
        "id: 1\nevent: step" in streamed[0], streamed       # the stream went on too
