"""/v1/maps: store, list, fetch, delete, bundled and extra map folders, API keys."""
import io

import pytest
from PIL import Image

from tests.helpers.api import ROWS, assert_error, client, optimal_length, plan, png, rows_png
from tests.helpers.grids import read_scen


def test_maps_lifecycle_and_restart(tmp_path):
    with client(tmp_path) as c:
        r = c.post("/v1/maps", json={"map": {"format": "rows", "rows": ROWS}, "name": "demo"})
        assert r.status_code == 201
        meta = r.json()
        mid = meta["map_id"]
        assert meta["width"] == 10 and meta["height"] == 5 and meta["created"] is True
        again = c.post("/v1/maps", json={"map": {"format": "cells", "cells": [
            [1 if ch == "@" else 0 for ch in row] for row in ROWS]}})
        assert again.json()["map_id"] == mid and again.json()["created"] is False
        up = c.post("/v1/maps", files={"map": ("x.png", rows_png(ROWS))})
        assert up.status_code == 201 and up.json()["map_id"] == mid
        assert mid in [m["map_id"] for m in c.get("/v1/maps").json()["maps"]]
        assert c.get(f"/v1/maps/{mid}").json()["name"] == "demo"
        img = Image.open(io.BytesIO(c.get(f"/v1/maps/{mid}/image").content))
        assert img.size == (10, 5)
        r = plan(c, map=None, map_id=mid, algorithm="astar")
        assert r.json()["map_id"] == mid
        assert r.json()["metrics"]["length"] == pytest.approx(optimal_length())
    with client(tmp_path) as c:   # a new app over the same data dir
        assert c.get(f"/v1/maps/{mid}").status_code == 200
        assert plan(c, map=None, map_id=mid).status_code == 200
        assert_error(c.delete(f"/v1/maps/{mid}"), 409, "READ_ONLY_MAP")   # demo@1 uses it
        assert c.delete("/v1/maps/demo").status_code == 204
        assert c.delete(f"/v1/maps/{mid}").status_code == 204
        assert_error(c.get(f"/v1/maps/{mid}"), 404, "UNKNOWN_MAP")
        assert_error(c.delete(f"/v1/maps/{mid}"), 404, "UNKNOWN_MAP")
        assert_error(plan(c, map=None, map_id=mid), 404, "UNKNOWN_MAP")


def test_bundled_maps(c):
    maps = {m["map_id"]: m for m in c.get("/v1/maps").json()["maps"]}
    assert {"paper-outdoor-30", "paper-maze-60", "paper-solar-100", "warehouse-300x200"} <= set(maps)
    m = maps["paper-maze-60"]
    assert m["bundled"] and m["width"] == 60 and m["start"] == {"x": 1, "y": 1}
    r = plan(c, map=None, map_id="paper-maze-60", start=m["start"], goal=m["goal"])
    assert r.status_code == 200
    assert_error(c.delete("/v1/maps/paper-maze-60"), 409, "READ_ONLY_MAP")


@pytest.mark.parametrize("mid", ["../../etc/passwd", "..%2F..%2Fetc", "m" + "0" * 24,
                                 "M0123", "%00", "a" * 300, "bay@%C2%B2",
                                 "bay@\u00b2", "bay@1234567890123", "bay@-1", "bay@"])
def test_hostile_map_ids(c, mid):
    r = c.get(f"/v1/maps/{mid}")
    assert r.status_code == 404 and r.json()["error"]["code"] in ("UNKNOWN_MAP", "NOT_FOUND")
    if len(mid) > 200:        # longer than any id: a schema error
        assert_error(plan(c, map=None, map_id=mid), 422, "INVALID_REQUEST")
    else:
        assert_error(plan(c, map=None, map_id=mid), 404, "UNKNOWN_MAP")


def test_api_key_guards_writes_and_work(tmp_path):
    with client(tmp_path, api_key="s3cret") as c:
        body = {"map": {"format": "rows", "rows": ROWS}}
        assert_error(c.post("/v1/maps", json=body), 401, "UNAUTHORIZED")
        assert_error(c.post("/v1/maps", json=body, headers={"X-API-Key": "wrong"}), 401,
                     "UNAUTHORIZED")
        r = c.post("/v1/maps", json=body, headers={"X-API-Key": "s3cret"})
        assert r.status_code == 201
        mid = r.json()["map_id"]
        assert_error(c.delete(f"/v1/maps/{mid}"), 401, "UNAUTHORIZED")
        assert c.delete(f"/v1/maps/{mid}", headers={"X-API-Key": "s3cret"}).status_code == 204
        assert_error(plan(c), 401, "UNAUTHORIZED")          # planning is work: it needs it
        assert plan(c, map=None, map_id="paper-maze-60", start={"x": 1, "y": 1},
                    goal={"x": 57, "y": 57}) .status_code == 401


def test_extra_map_dirs_list_movingai_maps(tmp_path, movingai_dir):
    with client(tmp_path, extra_maps_dirs=[movingai_dir]) as c:
        ids = {m["map_id"] for m in c.get("/v1/maps").json()["maps"]}
        assert {"movingai-den520d", "paper-maze-60"} <= ids
        (sx, sy), (gx, gy), optimal = read_scen(movingai_dir / "random-32-32-10-random-1.scen")[-1]
        r = plan(c, map=None, map_id="movingai-random-32-32-10", start={"x": sx, "y": sy},
                 goal={"x": gx, "y": gy}, algorithm="jps")
        assert r.json()["metrics"]["length"] == pytest.approx(optimal, abs=1e-4)


def test_the_map_cache_holds_its_byte_budget(tmp_path):
    import numpy as np
    budget = 40 * 1024 * 1024
    with client(tmp_path, map_cache_bytes=budget) as c:
        store = c.app.state.svc.resources.store
        ids = []
        for seed in range(3):
            b = np.random.default_rng(seed).random((800, 800)) < 0.1
            b[0, 0] = b[-1, -1] = False
            ids.append(c.post("/v1/maps/upload", files={"map": ("m.png", png(
                np.where(b, 0, 255).astype(np.uint8)))}).json()["map_id"])
        for mid in ids:
            for radius in (0, 1, 2, 3):
                for opts in ({}, {"connectivity": 4}, {"goal_tolerance": 1}):
                    r = plan(c, map=None, map_id=mid, start={"x": 0, "y": 0},
                             goal={"x": 799, "y": 799}, algorithm="astar",
                             options={**opts, "inflation_radius": radius})
                    assert r.status_code in (200, 422), r.text
                    assert store.cache_stats()["bytes"] <= budget, store.cache_stats()


def test_an_anonymous_upload_is_not_labelled_with_another_name(c):
    grid = {"format": "rows", "rows": ["....", ".@@.", "...."]}
    named = c.post("/v1/maps", json={"map": grid, "name": "dock-3"})
    assert named.status_code == 201 and named.json()["name"] == "dock-3"
    again = c.post("/v1/maps", json={"map": grid})
    assert again.status_code in (200, 201), again.text
    assert again.json()["map_id"] == named.json()["map_id"]      # the same content
    assert again.json().get("name") is None


def test_an_unknown_map_names_the_near_ones_and_where_the_list_is(tmp_path):
    with client(tmp_path) as c:
        assert c.put("/v1/maps/bay-3", json={"map": {"format": "rows", "rows": ["..."]}}
                     ).status_code in (200, 201)
        for ref, near in (("paper-maze-6", "paper-maze-60"), ("bay-4", "bay-3"),
                          ("bay3@2", "bay-3")):
            e = assert_error(c.post("/v1/plan", json={"map_id": ref, "start": {"x": 0, "y": 0},
                                                      "goal": {"x": 1, "y": 0}}),
                             404, "UNKNOWN_MAP")
            assert near in e["details"]["near"] and near in e["message"], e
            assert "GET /v1/maps" in e["message"]
        e = assert_error(c.get("/v1/maps/zzzzzzzz"), 404, "UNKNOWN_MAP")
        assert e["details"]["near"] == [] and "GET /v1/maps" in e["message"]
