"""Two `planner serve` replicas on one real Redis: maps, versions and edits are shared at
once, concurrent edits lose nothing, a killed replica leaves no half version, Redis
restarts lose no acknowledged version, and a Redis outage degrades to serving maps in
memory."""
import signal
import threading
import time

import httpx
import numpy as np
import pytest

from tests.helpers.api import rows_png
from tests.helpers.redis_server import RedisProcess, running_redis
from tests.helpers.server import kill_during, replicas_on_redis, running_server

pytestmark = pytest.mark.slow
ROWS = ["." * 12] * 4
MAP = {"format": "rows", "rows": ROWS}
Q = {"start": {"x": 0, "y": 1}, "goal": {"x": 11, "y": 1}, "algorithm": "astar"}


@pytest.fixture
def cluster(tmp_path):
    with replicas_on_redis(tmp_path) as c:
        yield c


def plan(base, map_id="bay", q=Q):
    r = httpx.post(base + "/v1/plan", json={"map_id": map_id, **q}, timeout=30)
    assert r.status_code == 200, r.text
    return r.json()


def block(x, y):
    return {"op": "block", "rect": {"x0": x, "y0": y, "x1": x, "y1": y}}


def test_a_put_on_one_is_planned_on_by_the_other(cluster):
    _, (a, _), (b, _) = cluster
    assert httpx.put(a + "/v1/maps/bay", json={"map": MAP}).status_code == 200
    assert plan(b)["map_version"] == "bay@1"
    r = httpx.put(b + "/v1/maps/dock/upload", files={"map": ("m.png", rows_png(ROWS))})
    assert r.status_code == 200 and plan(a, "dock")["map_version"] == "dock@1"


def test_a_patch_on_one_is_seen_by_the_others_very_next_plan(cluster):
    _, (a, _), (b, _) = cluster
    httpx.put(a + "/v1/maps/bay", json={"map": MAP})
    assert plan(b)["metrics"]["length"] == 11.0          # b now has version 1 in memory
    for k in range(5):
        wall = [block(6, y) for y in range(0, 3)] if k % 2 == 0 else \
            [{"op": "clear", "rect": {"x0": 0, "y0": 0, "x1": 11, "y1": 3}}]
        r = httpx.patch(a + "/v1/maps/bay", json={"operations": wall})
        assert r.status_code == 200, r.text
        seen = plan(b)
        assert seen["map_version"] == f"bay@{k + 2}"
        assert (seen["metrics"]["length"] > 11.0) == (k % 2 == 0)


def test_concurrent_patches_from_both_lose_nothing(cluster):
    _, (a, _), (b, _) = cluster
    httpx.put(a + "/v1/maps/bay", json={"map": {"format": "rows", "rows": ["." * 40] * 10}})
    cells = [(x, y) for y in range(10) for x in range(0, 40, 2)][:60]
    errors = []

    def edit(base, mine):
        with httpx.Client(timeout=60) as c:
            for x, y in mine:
                r = c.patch(base + "/v1/maps/bay", json={"operations": [block(x, y)]})
                if r.status_code != 200:
                    errors.append(r.text)

    threads = [threading.Thread(target=edit, args=(base, cells[k::4]))
               for k, base in enumerate([a, b, a, b])]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors[:3]
    info = httpx.get(b + "/v1/maps/bay").json()
    assert info["version"] == 1 + len(cells) and info["blocked_cells"] == len(cells)
    # with if_version, the loser of a race is told
    v = info["version"]
    codes = []

    def guarded(base):
        codes.append(httpx.patch(base + "/v1/maps/bay", json={
            "operations": [block(1, 1)], "if_version": v}).status_code)
    ts = [threading.Thread(target=guarded, args=(base,)) for base in (a, b, a, b)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert sorted(codes) == [200, 409, 409, 409]


def test_kill_9_mid_put_leaves_no_half_version(tmp_path):
    with running_redis(tmp_path / "redis") as redis, \
            running_server(tmp_path / "b", store_url=redis.url, warm_up="false") as (b, _):
        rng = np.random.default_rng(0)
        big = ["".join("@" if v else "." for v in row) for row in rng.random((1500, 1500)) < 0.1]
        for attempt in range(4):
            with running_server(tmp_path / f"a{attempt}", store_url=redis.url,
                                warm_up="false") as (a, pa):
                kill_during(pa, lambda: httpx.put(a + "/v1/maps/big", json={"map": {
                    "format": "rows", "rows": big}}, timeout=60), 0.3 + 0.4 * attempt)
            versions = httpx.get(b + "/v1/maps/big/versions")
            if versions.status_code == 404:
                continue                       # killed before the commit: no version
            for v in versions.json()["versions"]:
                r = httpx.post(b + "/v1/plan", json={"map_id": v["map_id"],
                                                     "start": {"x": 0, "y": 0},
                                                     "goal": {"x": 1, "y": 0}}, timeout=60)
                assert r.status_code in (200, 422), r.text      # it exists, whole
                if r.status_code == 200:
                    assert r.json()["map_version"] == v["map_id"]


def test_redis_restart_loses_no_acknowledged_version(tmp_path):
    redis = RedisProcess(tmp_path / "redis").start()
    try:
        with running_server(tmp_path / "a", store_url=redis.url, warm_up="false") as (a, _):
            for k in range(5):
                r = httpx.put(a + "/v1/maps/bay", json={"map": {
                    "format": "rows", "rows": ["." * (5 + k)] * 3}})
                assert r.status_code == 200
            redis.kill(signal.SIGKILL)                   # no shutdown save
            redis = RedisProcess(tmp_path / "redis", redis.port).start()
            versions = httpx.get(a + "/v1/maps/bay/versions").json()["versions"]
            assert [v["version"] for v in versions] == [1, 2, 3, 4, 5]
            small = {"start": {"x": 0, "y": 0}, "goal": {"x": 8, "y": 2}}
            assert plan(a, "bay@5", small)["map_version"] == "bay@5"
    finally:
        redis.kill(signal.SIGTERM)


def test_redis_down_reads_from_memory_writes_503_readyz_says_so(tmp_path):
    redis = RedisProcess(tmp_path / "redis").start()
    try:
        with running_server(tmp_path / "a", store_url=redis.url, warm_up="false") as (a, _):
            httpx.put(a + "/v1/maps/bay", json={"map": MAP})
            assert plan(a)["map_version"] == "bay@1"
            redis.kill(signal.SIGKILL)
            assert plan(a)["map_version"] == "bay@1"        # served from memory
            r = httpx.put(a + "/v1/maps/bay", json={"map": MAP})
            assert r.status_code == 503 and r.json()["error"]["code"] == "STORE_UNAVAILABLE"
            assert r.headers["retry-after"]
            r = httpx.post(a + "/v1/plan", json={"map_id": "other", **Q})
            assert r.status_code == 503 and r.json()["error"]["code"] == "STORE_UNAVAILABLE"
            r = httpx.get(a + "/readyz")
            assert r.status_code == 503 and r.json()["status"] == "store_unavailable"
            assert httpx.get(a + "/healthz").status_code == 200
            redis = RedisProcess(tmp_path / "redis", redis.port).start()
            for _ in range(50):
                if httpx.get(a + "/readyz").status_code == 200:
                    break
                time.sleep(0.1)
            assert httpx.get(a + "/readyz").status_code == 200
            assert httpx.put(a + "/v1/maps/bay", json={"map": MAP}).status_code == 200
    finally:
        redis.kill(signal.SIGTERM)
