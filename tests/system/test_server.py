"""Against a real uvicorn server on a free port: uploads, concurrency, restart."""
from concurrent.futures import ThreadPoolExecutor

import httpx
import numpy as np
import pytest

from tests.helpers.api import ROWS, rows_png
from tests.helpers.server import running_server

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with running_server(tmp_path_factory.mktemp("srv")) as (base, proc):
        yield base


def test_multipart_png_upload(server):
    r = httpx.post(server + "/v1/plan", files={"map": ("m.png", rows_png(ROWS), "image/png")},
                   data={"start": "0,0", "goal": "9,4", "algorithm": "astar"}, timeout=30)
    assert r.status_code == 200, r.text
    assert r.json()["path"][-1] == {"x": 9, "y": 4}
    r = httpx.post(server + "/v1/maps", files={"map": ("m.png", rows_png(ROWS), "image/png")},
                   timeout=30)
    assert r.status_code == 201


def test_concurrent_results_equal_sequential(server):
    maps = httpx.get(server + "/v1/maps").json()["maps"]
    wh = next(m for m in maps if m["map_id"] == "warehouse-300x200")
    img = httpx.get(server + "/v1/maps/warehouse-300x200/image").content
    from planner_core.formats import decode_map_bytes
    blocked = decode_map_bytes(img).blocked
    rng = np.random.default_rng(0)
    free = np.argwhere(~blocked)
    bodies = []
    for i in range(48):
        (sy, sx), (gy, gx) = free[rng.integers(len(free), size=2)]
        bodies.append({"map_id": wh["map_id"], "start": {"x": int(sx), "y": int(sy)},
                       "goal": {"x": int(gx), "y": int(gy)},
                       "algorithm": ["astar", "adaptive_astar", "bidirectional_astar"][i % 3]})

    def call(b):
        r = httpx.post(server + "/v1/plan", json=b, timeout=60)
        j = r.json()
        return r.status_code, j.get("path"), j.get("metrics", {}).get("length")

    sequential = [call(b) for b in bodies]
    with ThreadPoolExecutor(16) as ex:
        concurrent = list(ex.map(call, bodies))
    assert concurrent == sequential
    assert sum(s == 200 for s, _, _ in sequential) >= 40


def test_unknown_route_and_bad_body_over_http(server):
    r = httpx.post(server + "/v1/plan", content=b"\xff\xfe garbage",
                   headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and r.json()["error"]["code"] == "INVALID_REQUEST"
    r = httpx.get(server + "/nope")
    assert r.status_code == 404 and r.json()["error"]["code"] == "NOT_FOUND"
