"""Faults against a real server: planning budgets, disconnecting clients, kill -9 during
uploads, SIGTERM with requests in flight, restarts; and CORS closed unless configured."""
import os
import re
import signal
import threading
import time

import httpx
import numpy as np
import pytest

from planner_core.formats import decode_map_bytes
from tests.helpers.api import png
from tests.helpers.server import running_server

pytestmark = pytest.mark.slow

BIG = 2500      # an empty BIG x BIG map: Dijkstra corner to corner takes ~1 s here


def big_map(base) -> str:
    r = httpx.post(base + "/v1/maps", files={"map": ("big.png", png(np.full((BIG, BIG), 255,
                                                                          np.uint8)))})
    assert r.status_code == 201, r.text
    return r.json()["map_id"]


def slow_plan(base, mid, timeout_ms, client_timeout=60.0):
    return httpx.post(base + "/v1/plan", json={
        "map_id": mid, "start": {"x": 0, "y": 0}, "goal": {"x": BIG - 1, "y": BIG - 1},
        "algorithm": "dijkstra", "options": {"timeout_ms": timeout_ms}}, timeout=client_timeout)


def in_flight(base) -> float:
    text = httpx.get(base + "/metrics").text
    return float(re.search(r"^planner_requests_in_flight (\S+)$", text, re.M).group(1))


@pytest.fixture(scope="module")
def single_slot(tmp_path_factory):
    with running_server(tmp_path_factory.mktemp("slot"), planner_concurrency=1,
                        queue_limit=0) as (base, proc):
        yield base, big_map(base)


def test_timeout_is_prompt_and_frees_the_slot(single_slot):
    base, mid = single_slot
    t0 = time.monotonic()
    r = slow_plan(base, mid, 150)
    elapsed = time.monotonic() - t0
    assert r.status_code == 422 and r.json()["error"]["code"] == "TIMEOUT"
    d = r.json()["error"]["details"]
    assert d["reason"] == "timeout_ms" and d["expanded_nodes"] > 0
    assert elapsed < 2.0, elapsed
    # the one slot is free again at once
    assert slow_plan(base, mid, 150).json()["error"]["code"] == "TIMEOUT"
    assert in_flight(base) == 0


def test_disconnecting_client_does_not_leak_a_slot(single_slot):
    base, mid = single_slot
    with pytest.raises(httpx.TimeoutException):
        slow_plan(base, mid, 3000, client_timeout=0.2)   # the client gives up and goes
    # while its plan still runs, the single slot is taken: OVERLOADED, not a queue
    busy = httpx.post(base + "/v1/plan", json={
        "map_id": mid, "start": {"x": 0, "y": 0}, "goal": {"x": 1, "y": 1}})
    assert busy.status_code == 503 and busy.headers["Retry-After"] == "1"
    assert busy.json()["error"]["code"] == "OVERLOADED"
    deadline = time.monotonic() + 10
    while in_flight(base) != 0:
        assert time.monotonic() < deadline, "slot never released"
        time.sleep(0.1)
    ok = httpx.post(base + "/v1/plan", json={
        "map_id": mid, "start": {"x": 0, "y": 0}, "goal": {"x": 5, "y": 5}, "algorithm": "astar"})
    assert ok.status_code == 200


def test_kill_9_during_uploads_keeps_every_acknowledged_map(tmp_path):
    data = tmp_path / "store"
    rng = np.random.default_rng(0)
    maps = [np.where(rng.random((60, 80)) < 0.3, 0, 255).astype(np.uint8) for _ in range(400)]
    acked: dict[str, np.ndarray] = {}
    stop = threading.Event()
    with running_server(data) as (base, proc):
        def upload(k):
            with httpx.Client(timeout=10) as c:
                for i in range(k, len(maps), 4):
                    if stop.is_set():
                        return
                    try:
                        r = c.post(base + "/v1/maps", files={"map": ("m.png", png(maps[i]))})
                    except httpx.HTTPError:
                        return
                    if r.status_code == 201:
                        acked[r.json()["map_id"]] = maps[i] == 0
        threads = [threading.Thread(target=upload, args=(k,)) for k in range(4)]
        for t in threads:
            t.start()
        while len(acked) < 40:
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        stop.set()
        for t in threads:
            t.join()
    assert len(acked) >= 40
    with running_server(data) as (base, proc):
        listed = {m["map_id"] for m in httpx.get(base + "/v1/maps").json()["maps"]}
        assert set(acked) <= listed
        for mid, blocked in acked.items():
            meta = httpx.get(f"{base}/v1/maps/{mid}").json()
            assert (meta["width"], meta["height"]) == (80, 60)
            img = httpx.get(f"{base}/v1/maps/{mid}/image").content
            assert (decode_map_bytes(img).blocked == blocked).all()
        # every listed map, acknowledged or not, is whole
        for mid in listed - set(acked):
            if mid.startswith("m"):
                assert httpx.get(f"{base}/v1/maps/{mid}/image").status_code == 200
    assert not list((data / "maps").glob(".tmp-*"))


def test_sigterm_drains_in_flight_requests(tmp_path):
    with running_server(tmp_path / "d") as (base, proc):
        mid = big_map(base)
        result = {}

        def call():
            result["r"] = slow_plan(base, mid, 60_000)
        t = threading.Thread(target=call)
        t.start()
        time.sleep(0.3)
        proc.send_signal(signal.SIGTERM)
        t.join(60)
        assert result["r"].status_code == 200, result["r"].text[:300]
        assert result["r"].json()["metrics"]["expanded_nodes"] > 100_000
        # uvicorn drains, then re-raises the SIGTERM it caught (exit status -15)
        assert proc.wait(30) in (0, -signal.SIGTERM)


def test_cors_closed_by_default_and_configurable(tmp_path):
    pre = {"Origin": "http://dispatcher.example", "Access-Control-Request-Method": "POST"}
    with running_server(tmp_path / "a") as (base, _):
        r = httpx.options(base + "/v1/plan", headers=pre)
        assert "access-control-allow-origin" not in r.headers
    with running_server(tmp_path / "b", cors_origins='["http://dispatcher.example"]') as (base, _):
        r = httpx.options(base + "/v1/plan", headers=pre)
        assert r.headers["access-control-allow-origin"] == "http://dispatcher.example"
