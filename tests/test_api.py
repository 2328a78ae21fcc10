"""Every endpoint, map format and error code through the HTTP client."""
import base64
import io
import json

import numpy as np
import pytest
from PIL import Image

from apiutil import ROWS, assert_error, b64, client, png, rows_png
from oracle import check_path, distances
from planner_core.formats.movingai import rows_to_blocked

START, GOAL = {"x": 0, "y": 0}, {"x": 9, "y": 4}
BLOCKED = rows_to_blocked(ROWS)


@pytest.fixture
def c(tmp_path):
    with client(tmp_path) as cl:
        yield cl


def plan(c, **body):
    body.setdefault("map", {"format": "rows", "rows": ROWS})
    body.setdefault("start", START)
    body.setdefault("goal", GOAL)
    return c.post("/v1/plan", json=body)


def optimal_length(start=(0, 0), goal=(9, 4)):
    return distances(BLOCKED, start)[goal[1], goal[0]]


@pytest.mark.parametrize("mapinput", [
    {"format": "rows", "rows": ROWS},
    {"format": "cells", "cells": [[1 if ch == "@" else 0 for ch in r] for r in ROWS]},
    {"format": "movingai", "text": "type octile\nheight 5\nwidth 10\nmap\n" + "\n".join(ROWS)},
    {"format": "png_base64", "data": b64(rows_png(ROWS))},
    {"format": "occupancy_grid", "width": 10, "height": 5,
     "data": [100 if ch == "@" else 0 for r in reversed(ROWS) for ch in r]},
], ids=["rows", "cells", "movingai", "png", "occupancy_grid"])
def test_plan_every_format(c, mapinput):
    r = plan(c, map=mapinput, algorithm="astar")
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["status"] == "ok" and body["optimal"] is True
    assert "grid_path" not in body        # only sent when smoothing changed the path
    path = [(p["x"], p["y"]) for p in body["path"]]
    length = check_path(BLOCKED, path, (0, 0), (9, 4))
    assert length == pytest.approx(optimal_length())
    m = body["metrics"]
    assert m["grid_path_length"] == pytest.approx(length) and m["expanded_nodes"] > 0
    assert set(m) >= {"planning_time_ms", "length", "length_m", "grid_path_length",
                      "expanded_nodes", "waypoints", "turns_ge_45"}


def test_world_path_ros_convention(c):
    og = {"format": "occupancy_grid", "width": 3, "height": 2, "resolution": 0.5,
          "origin": {"x": 10.0, "y": -2.0}, "data": [0] * 6}
    r = plan(c, map=og, start={"x": 0, "y": 1}, goal={"x": 2, "y": 0}, algorithm="astar")
    body = r.json()
    # (0, 1) is the bottom-left cell: centre at origin + res/2
    assert body["world_path"][0] == pytest.approx({"x": 10.25, "y": -1.75})
    assert body["world_path"][-1] == pytest.approx({"x": 11.25, "y": -1.25})
    assert body["metrics"]["length_m"] == pytest.approx(body["metrics"]["length"] * 0.5)


def test_default_algorithm_is_the_papers(c):
    body = plan(c).json()
    assert body["algorithm"] == "adaptive_astar"
    assert body["options"]["smoothing"] == "redundant_point_deletion"
    cells = [(p["x"], p["y"]) for p in body["grid_path"]]
    assert check_path(BLOCKED, cells, (0, 0), (9, 4)) == pytest.approx(
        body["metrics"]["grid_path_length"])
    assert body["metrics"]["length"] <= body["metrics"]["grid_path_length"] + 1e-9


def test_render_and_accept_png(c):
    body = plan(c, render=True).json()
    im = Image.open(io.BytesIO(base64.b64decode(body["overlay_png"])))
    assert im.format == "PNG" and im.width >= 10 * 20
    r = c.post("/v1/plan", json={"map": {"format": "rows", "rows": ROWS}, "start": START,
                                 "goal": GOAL}, headers={"Accept": "image/png"})
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    assert Image.open(io.BytesIO(r.content)).format == "PNG"


@pytest.mark.parametrize("name,data", [
    ("m.png", rows_png(ROWS)),
    ("m.pgm", b"P5\n10 5\n255\n" + bytes(0 if ch == "@" else 255 for r in ROWS for ch in r)),
    ("m.map", ("type octile\nheight 5\nwidth 10\nmap\n" + "\n".join(ROWS)).encode()),
])
def test_multipart_upload(c, name, data):
    r = c.post("/v1/plan", files={"map": (name, data)},
               data={"start": "0,0", "goal": "9,4", "algorithm": "dijkstra",
                     "options": json.dumps({"connectivity": 4}), "resolution": "0.1"})
    assert r.status_code == 200, r.text
    body = r.json()
    path = [(p["x"], p["y"]) for p in body["path"]]
    length = check_path(BLOCKED, path, (0, 0), (9, 4), connectivity=4)
    assert length == pytest.approx(distances(BLOCKED, (0, 0), 4)[4, 9])
    assert body["metrics"]["length_m"] == pytest.approx(length * 0.1)


def test_multipart_errors(c):
    assert_error(c.post("/v1/plan", files={"map": ("m.png", b"not a png")},
                        data={"start": "0,0", "goal": "1,1"}), 422, "INVALID_MAP")
    assert_error(c.post("/v1/plan", files={"map": ("m.png", rows_png(ROWS))},
                        data={"start": "zero", "goal": "1,1"}), 422, "INVALID_REQUEST")
    assert_error(c.post("/v1/plan", files={"other": ("m.png", rows_png(ROWS))},
                        data={"start": "0,0", "goal": "1,1"}), 422, "INVALID_REQUEST")
    assert_error(c.post("/v1/plan", files={"map": ("m.png", rows_png(ROWS))},
                        data={"start": "0,0", "goal": "1,1", "options": "{bad"}),
                 422, "INVALID_REQUEST")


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


def test_algorithms_catalogue(c):
    body = c.get("/v1/algorithms").json()
    ids = {a["id"]: a for a in body["algorithms"]}
    assert {"astar", "dijkstra", "bidirectional_astar", "weighted_astar", "adaptive_astar"} <= set(ids)
    assert ids["astar"]["optimal"] and not ids["adaptive_astar"]["optimal"]
    assert ids["adaptive_astar"]["defaults"]["weight"] == "adaptive"
    for a in ids.values():
        assert a["name"] and a["description"] and a["reference"]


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
                                 "M0123", "%00", "a" * 300])
def test_hostile_map_ids(c, mid):
    r = c.get(f"/v1/maps/{mid}")
    assert r.status_code == 404 and r.json()["error"]["code"] in ("UNKNOWN_MAP", "NOT_FOUND")
    assert_error(plan(c, map=None, map_id=mid), 404, "UNKNOWN_MAP")


def test_api_key_guards_writes(tmp_path):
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
        assert plan(c).status_code == 200   # planning is not a write


@pytest.mark.parametrize("overrides,code", [
    ({"start": {"x": -1, "y": 0}}, "START_OUTSIDE_MAP"),
    ({"goal": {"x": 10, "y": 0}}, "GOAL_OUTSIDE_MAP"),
    ({"start": {"x": 3, "y": 1}}, "START_OCCUPIED"),
    ({"goal": {"x": 4, "y": 1}}, "GOAL_OCCUPIED"),
    ({"map": {"format": "rows", "rows": [".@.", ".@.", ".@."]}, "goal": {"x": 2, "y": 2}},
     "NO_VALID_PATH"),
    ({"algorithm": "rrt"}, "INVALID_PLANNER"),
    ({"map": {"format": "rows", "rows": ["..", "."]}}, "INVALID_MAP"),
    ({"map": {"format": "cells", "cells": [[0, 7]]}}, "INVALID_MAP"),
    ({"options": {"connectivity": 5}}, "INVALID_REQUEST"),
    ({"options": {"warp": True}}, "INVALID_REQUEST"),
    ({"options": {"timeout_ms": 10 ** 9}}, "INVALID_REQUEST"),
    ({"start": {"x": 1.5, "y": 0}}, "INVALID_REQUEST"),
    ({"start": {"x": "a", "y": 0}}, "INVALID_REQUEST"),
    ({"surprise": 1}, "INVALID_REQUEST"),
    ({"map_id": "paper-maze-60"}, "INVALID_REQUEST"),   # both map and map_id
])
def test_error_codes(c, overrides, code):
    assert_error(plan(c, **overrides), 422, code)


def test_timeout_code(c):
    big = {"format": "occupancy_grid", "width": 1500, "height": 1500, "data": [0] * 1500 ** 2}
    e = assert_error(plan(c, map=big, start={"x": 0, "y": 0}, goal={"x": 1499, "y": 1499},
                          algorithm="dijkstra", options={"max_expansions": 500}), 422, "TIMEOUT")
    assert e["details"]["expanded_nodes"] == 500


def test_size_limits(tmp_path):
    with client(tmp_path, max_cells=100, max_request_bytes=4096) as c:
        assert_error(plan(c, map={"format": "cells", "cells": [[0] * 20] * 20}), 413,
                     "MAP_TOO_LARGE")
        assert_error(c.post("/v1/plan", content=b"{" + b" " * 10000 + b"}",
                            headers={"Content-Type": "application/json"}), 413,
                     "PAYLOAD_TOO_LARGE")

        def chunks():   # no Content-Length: chunked transfer
            for _ in range(10):
                yield b" " * 1000
        assert_error(c.post("/v1/plan", content=chunks(),
                            headers={"Content-Type": "application/json"}), 413,
                     "PAYLOAD_TOO_LARGE")
        # a PNG whose header claims 100000 x 100000 pixels: refused before decoding
        assert_error(c.post("/v1/plan", files={"map": ("b.png", bomb_png())},
                            data={"start": "0,0", "goal": "0,0"}), 413, "MAP_TOO_LARGE")


def bomb_png() -> bytes:
    import struct
    import zlib
    small = png(np.zeros((1, 1), np.uint8))
    chunk = b"IHDR" + struct.pack(">IIBBBBB", 100000, 100000, 8, 0, 0, 0, 0)
    return (small[:8] + struct.pack(">I", 13) + chunk + struct.pack(">I", zlib.crc32(chunk))
            + small[33:])


def test_bad_bodies(c):
    assert_error(c.post("/v1/plan", content=b"{not json",
                        headers={"Content-Type": "application/json"}), 422, "INVALID_REQUEST")
    assert_error(c.post("/v1/plan", content=b"x=1",
                        headers={"Content-Type": "text/plain"}), 415, "UNSUPPORTED_MEDIA_TYPE")
    deep = b"[" * 5000 + b"]" * 5000
    assert_error(c.post("/v1/plan", content=deep, headers={"Content-Type": "application/json"}),
                 422, "INVALID_REQUEST")
    assert_error(c.get("/v1/nothing"), 404, "NOT_FOUND")
    assert_error(c.put("/v1/plan", json={}), 405, "METHOD_NOT_ALLOWED")


def test_overloaded(tmp_path):
    with client(tmp_path, planner_concurrency=1, queue_limit=0) as c:
        svc = c.app.state.svc
        svc.pool.admitted = svc.pool.limit     # every slot taken
        r = plan(c)
        assert_error(r, 503, "OVERLOADED")
        assert r.headers["Retry-After"] == "1"
        svc.pool.admitted = 0
        assert plan(c).status_code == 200


def test_health_ready_metrics(tmp_path):
    with client(tmp_path) as c:
        assert c.get("/healthz").json() == {"status": "ok"}
        assert c.get("/readyz").status_code == 200
        plan(c, algorithm="astar")
        text = c.get("/metrics").text
        assert 'planner_plans_total{algorithm="astar",result="ok"} 1.0' in text
        assert "planner_planning_time_ms_bucket" in text
        assert 'route="/v1/plan"' in text


def test_readyz_waits_for_warm_up(tmp_path):
    from apiutil import Settings, TestClient, create_app
    app = create_app(Settings(data_dir=tmp_path / "d", warm_up=True))
    with TestClient(app) as c:
        svc = app.state.svc
        assert svc.ready.wait(120)
        assert c.get("/readyz").status_code == 200


def test_openapi_documents_every_route(c):
    spec = c.get("/openapi.json").json()
    for p in ("/v1/plan", "/v1/compare", "/v1/plan/batch", "/v1/algorithms", "/v1/maps",
              "/v1/maps/{map_id}", "/v1/maps/{map_id}/image", "/healthz", "/readyz"):
        assert p in spec["paths"], p
    assert "multipart/form-data" in spec["paths"]["/v1/plan"]["post"]["requestBody"]["content"]
    import re
    refs = set(re.findall(r"#/components/schemas/([A-Za-z0-9_]+)", json.dumps(spec)))
    assert refs <= set(spec["components"]["schemas"]), refs - set(spec["components"]["schemas"])
    assert "/v1/costs" in spec["paths"]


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
    e = assert_error(c.post("/v1/costs", json={"map": {"format": "rows", "rows": ROWS},
                                               "sources": sources,
                                               "targets": [{"x": 3, "y": 1}]}), 422,
                     "GOAL_OCCUPIED")
    assert e["details"]["index"] == 0 and e["details"]["list"] == "targets"
    assert_error(c.post("/v1/costs", json={"map": {"format": "rows", "rows": ROWS},
                                           "sources": [], "targets": targets}), 422,
                 "INVALID_REQUEST")


def test_extra_map_dirs_list_movingai_maps(tmp_path, movingai_dir):
    with client(tmp_path, extra_maps_dirs=[movingai_dir]) as c:
        ids = {m["map_id"] for m in c.get("/v1/maps").json()["maps"]}
        assert {"movingai-den520d", "paper-maze-60"} <= ids
        from conftest import read_scen
        (sx, sy), (gx, gy), optimal = read_scen(movingai_dir / "random-32-32-10-random-1.scen")[-1]
        r = plan(c, map=None, map_id="movingai-random-32-32-10", start={"x": sx, "y": sy},
                 goal={"x": gx, "y": gy}, algorithm="jps")
        assert r.json()["metrics"]["length"] == pytest.approx(optimal, abs=1e-4)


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
