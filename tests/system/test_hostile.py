"""A hand-made corpus of hostile inputs against a real server: every one gets a 4xx with
the design's error body, none a 5xx; afterwards the server is healthy and its memory back
near its baseline."""
import base64
import json
import struct
import zlib

import httpx
import numpy as np
import pytest

from tests.helpers.api import ROWS, png, rows_png
from tests.helpers.server import running_server

pytestmark = pytest.mark.slow

LIMIT = 2 * 1024 * 1024


def bomb(width, height) -> bytes:
    small = png(np.zeros((1, 1), np.uint8))
    chunk = b"IHDR" + struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return small[:8] + struct.pack(">I", 13) + chunk + struct.pack(">I", zlib.crc32(chunk)) + small[33:]


def rss_kb(pid) -> int:
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError("no VmRSS")


ok_map = {"format": "rows", "rows": ROWS}
S, G = {"x": 0, "y": 0}, {"x": 9, "y": 4}


def plan_body(**kw):
    b = {"map": ok_map, "start": S, "goal": G}
    b.update(kw)
    return b


JSON_CASES = [
    ("truncated png", plan_body(map={"format": "png_base64",
                                     "data": base64.b64encode(rows_png(ROWS)[:40]).decode()})),
    ("gif as png", plan_body(map={"format": "png_base64",
                                  "data": base64.b64encode(b"GIF89a" + b"\0" * 30).decode()})),
    ("bomb header", plan_body(map={"format": "png_base64",
                                   "data": base64.b64encode(bomb(60000, 60000)).decode()})),
    ("0x0 rows", plan_body(map={"format": "rows", "rows": []})),
    ("empty row", plan_body(map={"format": "rows", "rows": [""]})),
    ("1xN", plan_body(map={"format": "rows", "rows": ["." * 50]}, goal={"x": 49, "y": 0})),
    ("ragged cells", plan_body(map={"format": "cells", "cells": [[0, 0], [0]]})),
    ("non-numeric cells", plan_body(map={"format": "cells", "cells": [["a", None]]})),
    ("nested cells", plan_body(map={"format": "cells", "cells": [[[0]]]})),
    ("occupancy wrong length", plan_body(map={"format": "occupancy_grid", "width": 3,
                                              "height": 3, "data": [0] * 8})),
    ("occupancy huge dims", plan_body(map={"format": "occupancy_grid", "width": 10 ** 9,
                                           "height": 10 ** 9, "data": []})),
    ("negative coords", plan_body(start={"x": -5, "y": -1})),
    ("huge coords", plan_body(goal={"x": 10 ** 30, "y": 2})),
    ("float coords", plan_body(goal={"x": 1.5, "y": 2})),
    ("string coords", plan_body(goal={"x": "1", "y": "x"})),
    ("nan option", plan_body(options={"weight": float("nan")})),
    ("inf option", plan_body(options={"timeout_ms": float("inf")})),
    ("negative option", plan_body(options={"inflation_radius": -3})),
    ("huge option", plan_body(options={"inflation_radius": 1e300})),
    ("huge expansions", plan_body(options={"max_expansions": 10 ** 40})),
    ("option object", plan_body(options={"connectivity": {"a": 1}})),
    ("options list", plan_body(options=[1, 2])),
    ("unknown field", plan_body(extra=True)),
    ("unknown map field", plan_body(map={**ok_map, "evil": 1})),
    ("nan origin", plan_body(map={**ok_map, "origin": {"x": float("nan"), "y": 0}})),
    ("zero resolution", plan_body(map={**ok_map, "resolution": 0})),
    ("traversal map_id", {"map_id": "../../../etc/passwd", "start": S, "goal": G}),
    ("null map_id", {"map_id": None, "start": S, "goal": G}),
    ("both map and id", plan_body(map_id="paper-maze-60")),
    ("unknown algorithm", plan_body(algorithm="'; DROP TABLE maps; --")),
    ("algorithm list", plan_body(algorithm=["astar"])),
    ("movingai lies", plan_body(map={"format": "movingai",
                                     "text": "type octile\nheight 99999\nwidth 99999\nmap\n"})),
    ("movingai binary", plan_body(map={"format": "movingai", "text": "\x00\x01\x02"})),
]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with running_server(tmp_path_factory.mktemp("hostile"), max_request_bytes=LIMIT,
                        max_cells=4_000_000) as (base, proc):
        yield base, proc


def check_error(r):
    assert 400 <= r.status_code < 500, (r.status_code, r.text[:300])
    body = r.json()
    assert set(body) == {"error"} and {"code", "message", "details"} <= set(body["error"])


def test_hostile_corpus(server):
    base, proc = server
    c = httpx.Client(base_url=base, timeout=30)
    c.post("/v1/plan", json=plan_body())          # warm the path before measuring memory
    before = rss_kb(proc.pid)
    for _ in range(3):
        for name, body in JSON_CASES:
            if name == "1xN":
                assert c.post("/v1/plan", json=body).status_code == 200
                continue
            check_error(c.post("/v1/plan", content=json.dumps(body),
                               headers={"Content-Type": "application/json"}))
        raw = [
            (b"{" * 100000, "application/json"),                    # deeply nested JSON
            (b"[" * 20000 + b"]" * 20000, "application/json"),
            (b"\xff\xfe\x00garbage", "application/json"),
            (b"start=1,1", "application/x-www-form-urlencoded"),
            (b"<xml/>", "application/xml"),
            (b"", "application/json"),
        ]
        for content, ctype in raw:
            check_error(c.post("/v1/plan", content=content, headers={"Content-Type": ctype}))
        # bodies over the limit, with and without Content-Length
        check_error(c.post("/v1/plan", content=b" " * (LIMIT + 10),
                           headers={"Content-Type": "application/json"}))
        check_error(c.post("/v1/plan", content=iter([b" " * 65536] * 40),
                           headers={"Content-Type": "application/json"}))
        # files under the wrong names, truncated, bombs
        for name, data in [("m.png", b"not a png at all"), ("m.png", rows_png(ROWS)[:30]),
                           ("m.png", bomb(100000, 100000)), ("m.pgm", b"P5\n999999 999999\n255\n"),
                           ("m.map", b"type octile\nheight 2\nwidth 2\nmap\n..\n"),
                           ("m.png", b"")]:
            check_error(c.post("/v1/plan", files={"map": (name, data)},
                               data={"start": "0,0", "goal": "1,1"}))
            check_error(c.post("/v1/maps", files={"map": (name, data)}))
        check_error(c.post("/v1/plan", files={"map": ("m.png", rows_png(ROWS))},
                           data={"start": "0,0", "goal": "1,1", "options": "[" * 5000}))
        for mid in ("..", "%2e%2e%2f", "m" + "f" * 24, "a/b", "x" * 5000):
            r = c.get(f"/v1/maps/{mid}")
            check_error(r)
            check_error(c.delete(f"/v1/maps/{mid}"))
    assert c.get("/healthz").json() == {"status": "ok"}
    assert c.post("/v1/plan", json=plan_body(algorithm="astar")).status_code == 200
    after = rss_kb(proc.pid)
    assert after < before + 150 * 1024, (before, after)   # within 150 MB of the baseline
    print(f"server RSS before {before / 1024:.0f} MB, after {after / 1024:.0f} MB")
