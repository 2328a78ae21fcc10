"""POST /v1/costs."""

import pytest

from tests.helpers.api import BLOCKED, ROWS, assert_error
from tests.helpers.oracle import distances


def test_cost_matrix_endpoint(c):
    sources = [{"x": 0, "y": 0}, {"x": 9, "y": 0}]
    targets = [{"x": 9, "y": 4}, {"x": 0, "y": 4}, {"x": 5, "y": 2}]
    r = c.post("/v1/costs", json={"map": {"format": "rows", "rows": ROWS, "resolution": 0.5},
                                  "sources": sources, "targets": targets})
    assert r.status_code == 200, r.text
    body = r.json()
    for i, s in enumerate(sources):
        dist = distances(BLOCKED, (s["x"], s["y"]))
        for j, t in enumerate(targets):
            assert body["costs"][i][j] == pytest.approx(dist[t["y"], t["x"]])
            assert body["costs_m"][i][j] == pytest.approx(dist[t["y"], t["x"]] * 0.5)
    # an occupied target is that target's error, not the request's
    r = c.post("/v1/costs", json={"map": {"format": "rows", "rows": ROWS}, "sources": sources,
                                  "targets": [{"x": 3, "y": 1}, {"x": 9, "y": 4}]})
    assert r.status_code == 200, r.text
    body = r.json()
    e = body["target_errors"][0]
    assert e["code"] == "GOAL_OCCUPIED" and e["details"]["index"] == 0
    assert e["details"]["list"] == "targets" and body["target_errors"][1] is None
    assert [row[0] for row in body["costs"]] == [None, None]
    assert [row[0] for row in body["reasons"]] == ["target_occupied"] * 2
    assert body["costs"][0][1] == pytest.approx(distances(BLOCKED, (0, 0))[4, 9])
    assert_error(c.post("/v1/costs", json={"map": {"format": "rows", "rows": ROWS},
                                           "sources": [], "targets": targets}), 422,
                 "INVALID_REQUEST")
