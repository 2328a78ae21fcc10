"""Nothing heavy on the event loop: every kind of route is driven at once with the largest
inputs its limits allow (JSON near the value limit, a file upload with its YAML, an edit at
its work bound, a compare of every algorithm, a full batch and cost matrix, a fleet, a
fleet session's errands and step for 200 robots, job results of megabytes polled by
several clients, metrics scrapes), and meanwhile:

- no callback of the server's event loop uses more than ``LOOP_CPU_MS`` of the loop
  thread's CPU (:mod:`tests.helpers.loopwatch`): the mechanism itself, which a machine's
  load cannot move, where wall-clock times on two shared cores can;
- a probe on fresh connections gets every ``/healthz`` within a kubelet's default timeout
  (1 s), the worst printed.

The clients run in processes of their own, so that their work does not delay the probe's
own thread."""
import base64
import io
from concurrent.futures import ProcessPoolExecutor

import httpx
import numpy as np
import pytest
from PIL import Image

from tests.helpers.loopwatch import slowest
from tests.helpers.probes import Liveness
from tests.helpers.server import running_server

pytestmark = pytest.mark.slow
N = 512                                           # the largest map here: max_cells = N²
LOOP_CPU_MS = 100                                 # the most one loop callback may compute


def png(blocked: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.where(blocked, 0, 255).astype(np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    watch = tmp_path_factory.mktemp("watch") / "callbacks.jsonl"
    with running_server(tmp_path_factory.mktemp("loop") / "data", loop_watch=watch,
                        max_cells=N * N,
                        max_batch_queries=2000, max_cost_pairs=40_000,
                        max_answer_points=2_000_000, max_json_values=600_000,
                        max_timeout_ms=3000, queue_limit=64) as (base, _):
        yield base, watch


def heavy_requests(base: str, mid: str, fleet: tuple[str, list[dict]]):
    rng = np.random.default_rng(0)
    b = rng.random((N, N)) < 0.15
    b[:2, :2] = b[-2:, -2:] = False
    rows = ["".join("@" if v else "." for v in r) for r in b]
    cells = [{"x": int(x), "y": int(y)} for x, y in rng.integers(0, N, (2000, 2))]
    start, goal = {"x": 0, "y": 0}, {"x": N - 1, "y": N - 1}
    yaml = ("# " + "x" * 60_000 + "\nresolution: 0.05\norigin: [0, 0, 0]\n"
            "occupied_thresh: 0.65\nfree_thresh: 0.2\nnegate: 0\n").encode()
    poly = [[N / 2 + N / 2 * np.cos(a), N / 2 + N / 2 * np.sin(a)]
            for a in np.linspace(0, 6.28, 400, endpoint=False)]
    yield "post", "/v1/plan", {"json": {"map": {"format": "rows", "rows": rows},
                                        "start": start, "goal": goal, "render": True}}
    yield "post", "/v1/plan", {"json": {"map": {"format": "png_base64", "data":
                                                base64.b64encode(png(b)).decode()},
                                        "start": start, "goal": goal}}
    yield "post", "/v1/plan/upload", {"files": {"map": ("m.png", png(b)),
                                                "map_yaml": ("m.yaml", yaml)},
                                      "data": {"start": "0,0", "goal": f"{N - 1},{N - 1}"}}
    yield "patch", "/v1/maps/big", {"json": {"operations": [{"op": "block", "polygon": poly}]
                                             * 3}}
    yield "post", "/v1/compare", {"json": {"map_id": mid, "start": start, "goal": goal,
                                           "algorithms": ["dijkstra", "astar", "jps",
                                                          "theta_star", "adaptive_astar"] * 4,
                                           "render": True, "include_expanded": True}}
    yield "post", "/v1/plan/batch", {"json": {"map_id": mid, "algorithm": "astar", "queries": [
        {"start": cells[k], "goal": cells[-1 - k]} for k in range(2000)]}}
    yield "post", "/v1/costs", {"json": {"map_id": mid, "sources": cells[:200],
                                         "targets": cells[200:400]}}
    yield "post", "/v1/fleet/plan", {"json": {"map_id": mid, "options": {"time_limit_ms": 3000},
                                              "robots": [{"id": f"r{k}", "start": cells[k],
                                                          "goal": cells[-1 - k]}
                                                         for k in range(150)]}}
    fid, robots = fleet
    yield "post", f"/v1/fleets/{fid}/errands", {"json": {"errands": [
        {"id": f"e{k}-{rng.integers(1 << 30)}", "cells": [cells[k]]} for k in range(200)]}}
    yield "post", f"/v1/fleets/{fid}/step", {"json": {"step": 0, "robots": robots,
                                                      "budget_ms": 2000}}
    yield "get", f"/v1/fleets/{fid}", {}
    yield "get", "/metrics", {}


def send(item) -> tuple[str, int]:
    base, method, path, kw = item
    with httpx.Client(timeout=120) as c:
        return path, c.request(method, base + path, **kw).status_code


def test_no_heavy_work_on_the_event_loop(server):
    base, watch = server
    rng = np.random.default_rng(1)
    b = rng.random((N, N)) < 0.15
    b[:2, :2] = b[-2:, -2:] = False
    mid = httpx.post(base + "/v1/maps/upload", files={"map": ("m.png", png(b))},
                     timeout=60).json()["map_id"]
    assert httpx.put(base + "/v1/maps/big/upload", files={"map": ("m.png", png(b))},
                     timeout=60).status_code == 200
    cells = [{"x": int(x), "y": int(y)} for x, y in rng.integers(0, N, (2000, 2))]
    job = httpx.post(base + "/v1/jobs", json={"kind": "batch", "request": {
        "map_id": mid, "algorithm": "dijkstra",
        "queries": [{"start": cells[k], "goal": cells[-1 - k]} for k in range(2000)]}},
        timeout=60).json()["job_id"]
    for _ in range(600):
        info = httpx.get(f"{base}/v1/jobs/{job}", timeout=60)
        if info.json()["status"] == "done":
            break
    assert len(info.content) > 1_000_000                  # a job result of megabytes
    free = np.argwhere(~b)
    pick = free[rng.choice(len(free), 200, replace=False)]
    robots = [{"id": f"r{k}", "cell": {"x": int(x), "y": int(y)}}
              for k, (y, x) in enumerate(pick)]
    fid = httpx.post(base + "/v1/fleets", json={"map_id": "big", "robots": robots},
                     timeout=60).json()["fleet_id"]
    work = [(base, *item) for item in heavy_requests(base, mid, (fid, robots))] * 2
    polls = [(base, "get", f"/v1/jobs/{job}", {}), (base, "get", "/metrics", {})] * 20
    with ProcessPoolExecutor(6) as pool:
        list(pool.map(send, work[:2]))                     # the processes are up
        watch.write_text("")                               # from here on
        with Liveness(base) as live:
            statuses = list(pool.map(send, work + polls))
    assert all(s < 500 for _, s in statuses), [x for x in statuses if x[1] >= 500]
    assert sum(s == 200 for _, s in statuses) >= len(statuses) * 0.8, statuses
    assert live.failures == 0 and len(live.times) > 20
    top = slowest(watch)
    print(f"worst /healthz {live.worst * 1000:.1f} ms over {len(live.times)} probes, "
          f"{len(statuses)} requests; the loop's heaviest callbacks: {top}")
    assert not top or top[0]["own_ms"] < LOOP_CPU_MS, top
    assert live.worst < 1.0, f"worst /healthz {live.worst * 1000:.0f} ms"


def test_the_serving_process_compiles_no_kernel_itself(server):
    """Its warm-up's child process compiled every group into numba's cache, and the
    server loaded them from there (compiling holds the GIL, and with it the loop, for up to
    seconds at a time; loading, for milliseconds)."""
    base, _ = server
    kernels = httpx.get(base + "/readyz", timeout=30).json()["kernels"]
    assert all(k["ready"] for k in kernels.values()), kernels
    assert {g: k["compiled"] for g, k in kernels.items()} == {g: 0 for g in kernels}, kernels
