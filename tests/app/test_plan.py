"""POST /v1/plan: every map format, the world frame, rendering, uploads, error codes and limits."""
import base64
import io
import json

import numpy as np
import pytest
from PIL import Image

from tests.helpers.api import (
    BLOCKED,
    GOAL,
    ROWS,
    START,
    assert_error,
    b64,
    client,
    optimal_length,
    plan,
    png,
    rows_png,
)
from tests.helpers.oracle import check_path, distances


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
    big = {"format": "occupancy_grid", "width": 1200, "height": 1200, "data": [0] * 1200 ** 2}
    e = assert_error(plan(c, map=big, start={"x": 0, "y": 0}, goal={"x": 1199, "y": 1199},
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
        svc.scheduler.in_flight["interactive"] = svc.scheduler.limit     # every slot taken
        r = plan(c)
        assert_error(r, 503, "OVERLOADED")
        assert r.headers["Retry-After"] == "1"
        svc.scheduler.in_flight["interactive"] = 0
        assert plan(c).status_code == 200


def test_a_named_map_is_never_planned_on_the_event_loop(tmp_path, monkeypatch):
    """Small plans run on the event loop, but not on a named map: finding its latest
    version asks the store's backend (Redis, or files), and nothing that does I/O may run
    on the loop (a hung Redis would stall /healthz)."""
    import asyncio
    with client(tmp_path) as c:
        assert c.put("/v1/maps/tiny", json={"map": {"format": "rows", "rows": ROWS}}
                     ).status_code in (200, 201)
        body = {"map_id": "tiny", "start": {"x": 0, "y": 0}, "goal": {"x": 9, "y": 4}}
        assert c.post("/v1/plan", json=body).status_code == 200     # now in the cache
        backend, seen = c.app.state.svc.resources.store.backend, []

        def spy(fn):
            def call(*a, **kw):
                try:
                    asyncio.get_running_loop()
                    seen.append("event loop")
                except RuntimeError:
                    seen.append("thread")
                return fn(*a, **kw)
            return call
        for name in ("record", "version"):
            monkeypatch.setattr(backend, name, spy(getattr(backend, name)))
        assert c.post("/v1/plan", json=body).status_code == 200
        assert seen and "event loop" not in seen, seen
