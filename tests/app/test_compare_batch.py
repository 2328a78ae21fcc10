"""POST /v1/compare and /v1/plan/batch."""
import base64
import io

import numpy as np
import pytest
from PIL import Image

from tests.helpers.api import BLOCKED, GOAL, ROWS, START, optimal_length, png
from tests.helpers.oracle import distances


def test_compare(c):
    r = c.post("/v1/compare", json={"map": {"format": "rows", "rows": ROWS}, "start": START,
                                    "goal": GOAL, "render": True})
    body = r.json()
    algos = [row["algorithm"] for row in body["results"]]
    assert algos == ["astar", "dijkstra", "bidirectional_astar", "adaptive_astar"]
    assert all(row["status"] == "ok" for row in body["results"])
    opt = optimal_length()
    for row in body["results"][:3]:
        assert row["metrics"]["grid_path_length"] == pytest.approx(opt)
    assert Image.open(io.BytesIO(base64.b64decode(body["overlay_png"]))).format == "PNG"
    r = c.post("/v1/compare", json={"map": {"format": "rows", "rows": ROWS}, "start": START,
                                    "goal": GOAL, "algorithms": ["astar", "nope"]})
    rows = r.json()["results"]
    assert r.status_code == 200 and rows[0]["status"] == "ok"
    assert rows[1]["status"] == "error" and rows[1]["error"]["code"] == "INVALID_PLANNER"


def test_batch_in_order_with_per_query_errors(c):
    queries = [{"start": {"x": 0, "y": 0}, "goal": {"x": x, "y": 4}} for x in range(10)]
    queries.append({"start": {"x": 0, "y": 0}, "goal": {"x": 3, "y": 1}})   # blocked
    queries.append({"start": {"x": 0, "y": 0}, "goal": {"x": 30, "y": 1}})  # outside
    r = c.post("/v1/plan/batch", json={"map": {"format": "rows", "rows": ROWS},
                                       "algorithm": "astar", "queries": queries})
    res = r.json()["results"]
    assert len(res) == 12
    dist = distances(BLOCKED, (0, 0))
    for x in range(10):
        if BLOCKED[4, x]:
            assert res[x]["error"]["code"] == "GOAL_OCCUPIED"
            continue
        assert res[x]["path"][-1] == {"x": x, "y": 4}
        assert res[x]["metrics"]["length"] == pytest.approx(dist[4, x])
    assert res[10]["error"]["code"] == "GOAL_OCCUPIED"
    assert res[11]["error"]["code"] == "GOAL_OUTSIDE_MAP"


def test_batch_and_compare_are_bounded_by_one_request_budget(c):
    import time
    n = 2000   # Dijkstra corner to corner takes well over 100 ms here
    mid = c.post("/v1/maps", files={"map": ("big.png", png(np.full((n, n), 255, np.uint8)))}
                 ).json()["map_id"]
    far = {"start": {"x": 0, "y": 0}, "goal": {"x": n - 1, "y": n - 1}}
    t0 = time.monotonic()
    r = c.post("/v1/plan/batch", json={"map_id": mid, "algorithm": "dijkstra",
                                       "options": {"timeout_ms": 100}, "queries": [far] * 40})
    assert time.monotonic() - t0 < 5
    codes = [row["error"]["code"] for row in r.json()["results"]]
    assert len(codes) == 40 and set(codes) == {"TIMEOUT"}
    r = c.post("/v1/compare", json={"map_id": mid, **far, "options": {"timeout_ms": 100},
                                    "algorithms": ["dijkstra"] * 6})
    assert {row["error"]["code"] for row in r.json()["results"]} == {"TIMEOUT"}
