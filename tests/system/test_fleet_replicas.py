"""A fleet session on two `planner serve` replicas sharing one real Redis: steps alternate
between them, concurrent steps of one session never both apply, and a replica killed
mid-step leaves the step either applied or not."""
import threading
import time

import httpx
import pytest

from tests.helpers.redis_server import running_redis
from tests.helpers.server import kill_during, replicas_on_redis, running_server

pytestmark = pytest.mark.slow
ROWS = ["." * 10] * 6
ROBOTS = [{"id": f"r{i}", "cell": {"x": i, "y": 0}, "heading": 1} for i in range(5)]


@pytest.fixture
def cluster(tmp_path):
    with replicas_on_redis(tmp_path) as c:
        yield c


def _session(base, step_ms=40, **options):
    assert httpx.put(base + "/v1/maps/bay", json={"map": {"format": "rows", "rows": ROWS}},
                     timeout=30).status_code in (200, 201)
    r = httpx.post(base + "/v1/fleets", json={"map_id": "bay", "robots": ROBOTS,
                                              "step_ms": step_ms, **options}, timeout=60)
    assert r.status_code == 201, r.text
    fid = r.json()["fleet_id"]
    r = httpx.post(f"{base}/v1/fleets/{fid}/errands", json={"errands": [
        {"id": f"e{k}", "cells": [{"x": k % 10, "y": 5}, {"x": (3 * k) % 10, "y": 2}]}
        for k in range(20)]}, timeout=30)
    assert len(r.json()["accepted"]) == 20
    return fid


def _step(base, fid, t, robots=ROBOTS, budget_ms=None, timeout=60):
    body = {"step": t, "robots": robots}
    if budget_ms:
        body["budget_ms"] = budget_ms
    return httpx.post(f"{base}/v1/fleets/{fid}/step", json=body, timeout=timeout)


def test_steps_alternate_between_replicas(cluster):
    _, (a, _), (b, _) = cluster
    fid = _session(a)
    last = None
    for t in range(12):                  # the robots report where they started: all late
        r = _step(a if t % 2 == 0 else b, fid, t)
        assert r.status_code == 200, r.text
        assert r.json()["step"] == t
        last = r
    again = _step(a, fid, 11)             # b answered step 11; a's retry is the same answer
    assert again.status_code == 200 and again.content == last.content
    for base in (a, b):
        info = httpx.get(f"{base}/v1/fleets/{fid}", timeout=30).json()
        assert info["step"] == 12


#: a rotation robot's forward move by heading (0 east, 1 south, 2 west, 3 north)
AHEAD = {0: (1, 0), 1: (0, 1), 2: (-1, 0), 3: (0, -1)}


def _done(robots, answer):
    """The robots after each does its first action."""
    out = []
    for r, row in zip(robots, answer["robots"]):
        x, y, h = r["cell"]["x"], r["cell"]["y"], r["heading"]
        a = row["actions"][0]
        if a == "F":
            x, y = x + AHEAD[h][0], y + AHEAD[h][1]
        h = (h + {"R": 1, "C": -1}.get(a, 0)) % 4
        out.append({"id": r["id"], "cell": {"x": x, "y": y}, "heading": h})
    return out


def test_with_fixed_rollouts_two_replicas_plan_exactly_as_one(cluster):
    """Every step is planned afresh from the stored state and its draws from the step's
    number: with a fixed number of rollouts the answers cannot depend on which replica
    served the step before, nor on its planner's history."""
    _, (a, _), (b, _) = cluster
    alone, shared = _session(a, 10_000, rollouts=4), _session(a, 10_000, rollouts=4)
    robots = {alone: ROBOTS, shared: ROBOTS}
    finished = 0
    for t in range(30):
        answers = {}
        for fid, base in ((alone, a), (shared, a if t % 2 else b)):
            r = _step(base, fid, t, robots[fid])
            assert r.status_code == 200, r.text
            answers[fid] = r.json()
            assert not answers[fid]["late"]
            robots[fid] = _done(robots[fid], answers[fid])
        for body in answers.values():
            body.pop("planning_ms")
        assert answers[alone] == answers[shared], t
        finished += len(answers[alone]["finished"])
    assert finished > 0


def test_concurrent_steps_of_one_session_never_both_apply(cluster):
    _, (a, _), (b, _) = cluster
    fid = _session(a, step_ms=300)
    for t in range(4):
        out = {}

        def go(base, key):
            out[key] = _step(base, fid, t)
        threads = [threading.Thread(target=go, args=(a, "a")),
                   threading.Thread(target=go, args=(b, "b"))]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        codes = sorted(r.status_code for r in out.values())
        assert codes in ([200, 200], [200, 409]), [r.text for r in out.values()]
        if codes == [200, 200]:            # the later one was a retry of the applied step
            assert out["a"].content == out["b"].content
        info = httpx.get(f"{a}/v1/fleets/{fid}", timeout=30).json()
        assert info["step"] == t + 1


def test_a_replica_killed_mid_step_loses_nothing(tmp_path):
    with running_redis(tmp_path / "redis") as redis, \
            running_server(tmp_path / "b", store_url=redis.url, warm_up="false") as (b, _):
        fid = _session(b)
        assert _step(b, fid, 0).status_code == 200
        for attempt in range(3):
            with running_server(tmp_path / f"a{attempt}", store_url=redis.url,
                                warm_up="false") as (a, pa):
                t = httpx.get(f"{b}/v1/fleets/{fid}", timeout=30).json()["step"]
                kill_during(pa, lambda: _step(a, fid, t, budget_ms=4000),
                            0.5 + 0.8 * attempt)
            # b serves step t once the dead replica's lease runs out; the step is applied
            # once, whether a had written it or not
            until = time.monotonic() + 30
            while True:
                r = _step(b, fid, t)
                if r.status_code != 409 or time.monotonic() > until:
                    break
                time.sleep(0.25)
            assert r.status_code == 200, r.text
            assert httpx.get(f"{b}/v1/fleets/{fid}", timeout=30).json()["step"] == t + 1


def _following(base, fid, steps, other=None):
    """A following session driven for ``steps`` steps, a progress call before and after
    each (every robot that may go does its action), the calls going round ``base`` and
    ``other``; every answer but its planning time and map version (each session's map
    is put anew), and the actions the robots did."""
    done = {r["id"]: 0 for r in ROBOTS}
    seen, k = [], 0

    def url():
        nonlocal k
        k += 1
        return base if other is None or k % 2 else other

    for t in range(steps):
        httpx.post(f"{url()}/v1/fleets/{fid}/progress", json={"robots": [
            {"id": rid, "done": d} for rid, d in done.items()]}, timeout=30).raise_for_status()
        r = httpx.post(f"{url()}/v1/fleets/{fid}/step", json={"step": t}, timeout=60)
        assert r.status_code == 200, r.text
        answer = r.json()
        answer.pop("planning_ms"), answer.pop("map_version")
        go = httpx.post(f"{url()}/v1/fleets/{fid}/progress", json={}, timeout=30)
        go.raise_for_status()
        seen += [answer, go.json()]
        for row in go.json()["robots"]:
            if row["go"]:
                done[row["id"]] += 1
    return seen, sum(done.values())


def test_two_replicas_answer_a_following_session_as_one(cluster):
    _, (a, _), (b, _) = cluster
    alone, moved = _following(a, _session(a, 5000, rollouts=2, follow=True), 10)
    shared, _ = _following(a, _session(a, 5000, rollouts=2, follow=True), 10, other=b)
    assert alone == shared
    assert moved >= 10
