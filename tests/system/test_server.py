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


def _access_lines(proc) -> list[dict]:
    import json
    lines = [ln for ln in proc.stdout_path.read_text().splitlines() if ln.startswith("{")]
    return [json.loads(ln) for ln in lines]


def test_access_log_one_json_line_per_request(tmp_path):
    """planner serve prints one JSON line per request on stdout, on by default: method,
    path, status, duration, request id, bytes and the client; PLANNER_ACCESS_LOG=false
    silences it."""
    import time
    with running_server(tmp_path / "on", all_kernels=False) as (base, proc):
        ok = httpx.post(base + "/v1/plan", json={"map_id": "paper-maze-60", "start": {
            "x": 1, "y": 1}, "goal": {"x": 57, "y": 57}}, timeout=60)
        bad = httpx.get(base + "/v1/maps/nope", headers={"X-Request-ID": "trace-me-1"})
        assert ok.status_code == 200 and bad.status_code == 404
        time.sleep(0.3)
        lines = _access_lines(proc)
    by_id = {ln["request_id"]: ln for ln in lines}
    line = by_id[ok.headers["x-request-id"]]
    assert (line["method"], line["path"], line["status"]) == ("POST", "/v1/plan", 200)
    assert line["bytes"] == len(ok.content) and line["client"] == "127.0.0.1"
    assert line["duration_ms"] > 0 and line["code"] is None
    miss = by_id["trace-me-1"]
    assert (miss["status"], miss["code"], miss["bytes"]) == (404, "UNKNOWN_MAP", len(bad.content))
    with running_server(tmp_path / "off", all_kernels=False, access_log="false") as (base, proc):
        httpx.get(base + "/v1/algorithms")
        time.sleep(0.3)
        assert _access_lines(proc) == []


def test_liveness_probes_leave_the_log_quiet(tmp_path):
    """/healthz is answered before the app (no request cycle): a probe, on a new
    connection each time as kubelet's and the image's HEALTHCHECK make them, logs nothing
    (uvicorn had logged each one as an invalid request)."""
    import urllib.request
    from pathlib import Path
    with running_server(tmp_path / "d", warm_up="false") as (base, proc):
        for _ in range(10):
            assert httpx.get(base + "/healthz", timeout=10).status_code == 200
            assert httpx.head(base + "/healthz", timeout=10).status_code == 200
            assert urllib.request.urlopen(base + "/healthz", timeout=10).status == 200
        with httpx.Client(timeout=10) as keep:         # and after a request on one connection
            assert keep.get(base + "/v1/algorithms").status_code == 200
            assert keep.get(base + "/healthz").status_code == 200
    assert "Invalid HTTP request" not in Path(proc.stderr_path).read_text()
