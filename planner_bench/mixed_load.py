"""``planner bench load``: valid and hostile clients at once against a real server, and a
liveness probe. Valid requests may only fail with a documented 503 OVERLOADED or, their
budget spent on a busy machine, TIMEOUT (counted apart); /healthz must answer throughout. Hostile clients send wrong types, garbage, bodies far over the JSON
limits, bodies that stall, idle connections, invalid HTTP, answers too long to send and
cost matrices too large to compute."""
from __future__ import annotations

import io
import json
import random
import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import numpy as np
from PIL import Image

from .report import machine, markdown_table, write
from .service import _free_port, _serve

VALID_CLIENTS, HOSTILE_CLIENTS = 48, 16
#: the liveness probe: GET /healthz every 50 ms on a new connection (a raw socket: an
#: httpx client would add ~20 ms of its own setup to every poll), for SECONDS
PROBE = """
import json, socket, sys, time
base, seconds = sys.argv[1], float(sys.argv[2])
host, port = base.rsplit("//", 1)[1].split(":")
times, failures, stop = [], 0, time.monotonic() + seconds
while time.monotonic() < stop:
    t0 = time.monotonic()
    try:
        with socket.create_connection((host, int(port)), timeout=5) as s:
            s.sendall(b"GET /healthz HTTP/1.1\\r\\nHost: probe\\r\\n\\r\\n")
            ok = s.recv(4096).startswith(b"HTTP/1.1 200")
    except OSError:
        ok = False
    times.append(time.monotonic() - t0)
    failures += not ok
    time.sleep(0.05)
print(json.dumps({"times": times, "failures": failures}))
"""


def _png(blocked: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.where(blocked, 0, 254).astype(np.uint8), "L").save(buf, format="PNG")
    return buf.getvalue()


def _zigzag(n: int) -> np.ndarray:
    blocked = np.zeros((n, n), bool)
    for i, y in enumerate(range(1, n - 1, 2)):
        blocked[y, :] = True
        blocked[y, n - 1 if i % 2 == 0 else 0] = False
    return blocked


def _raw(port: int, data: bytes, wait: float = 0.0) -> None:
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(data)
        if wait:
            time.sleep(wait)
        try:
            s.recv(4096)
        except OSError:
            pass


def _code(r: httpx.Response) -> str | None:
    try:
        return r.json()["error"]["code"]
    except (ValueError, KeyError, TypeError):
        return None


def _histogram(text: str, name: str) -> dict:
    """Count, sum and the share of observations under each bucket of a histogram in a
    Prometheus text answer."""
    buckets, count, total = {}, 0.0, 0.0
    for line in text.splitlines():
        if line.startswith(name + "_bucket"):
            le = line.split('le="')[1].split('"')[0]
            buckets[le] = float(line.rsplit(" ", 1)[1])
        elif line.startswith(name + "_count"):
            count = float(line.rsplit(" ", 1)[1])
        elif line.startswith(name + "_sum"):
            total = float(line.rsplit(" ", 1)[1])
    return {"count": count, "mean_ms": 1000 * total / count if count else None,
            "share_under": {le: n / count for le, n in buckets.items()} if count else {}}


def run(out: Path, movingai: Path, queries: int | None, quick: bool,
        seconds: float | None = None) -> dict:
    duration = seconds or (8.0 if quick else 30.0)
    port = _free_port()
    base = f"http://127.0.0.1:{port}"
    tmp = Path(out) / "load-data"
    env = {"PLANNER_DATA_DIR": str(tmp), "PLANNER_PORT": str(port), "PLANNER_HOST": "127.0.0.1",
           "PLANNER_BODY_TIMEOUT_S": "2", "PLANNER_HEADER_TIMEOUT_S": "2"}
    planner = shutil.which("planner")
    cmd = ([planner] if planner else [sys.executable, "-m", "planner_cli"]) + ["serve"]
    rng = np.random.default_rng(3)
    small = rng.random((64, 64)) < 0.2
    small[:1, :1] = small[-1:, -1:] = False
    stats = {"valid": 0, "valid_503": 0, "valid_timeouts": 0, "valid_failures": 0,
             "hostile": 0,
             "hostile_5xx": 0, "failures": []}
    lock = threading.Lock()
    with _serve(cmd, env, port, "/readyz") as (srv, proc):
        sid = httpx.post(base + "/v1/maps", files={"map": ("s.png", _png(small))}).json()["map_id"]
        zid = httpx.post(base + "/v1/maps", files={"map": ("z.png", _png(_zigzag(1024)))},
                         timeout=60).json()["map_id"]
        ys, xs = np.nonzero(~small)
        cells = [{"x": int(x), "y": int(y)} for x, y in zip(xs, ys)]
        stop = time.monotonic() + duration

        def valid_client(k: int):
            r_ = random.Random(k)
            with httpx.Client(base_url=base, timeout=60) as c:
                while time.monotonic() < stop:
                    a, b = r_.sample(cells, 2)
                    kind = r_.randrange(6)
                    if kind == 0:
                        r = c.post("/v1/plan", json={"map_id": sid, "start": a, "goal": b,
                                                     "algorithm": "astar"})
                        good = r.status_code in (200, 422)   # 422: no path between the two
                    elif kind == 1:
                        r = c.post("/v1/plan", json={"map_id": "paper-maze-60",
                                                     "start": {"x": 1, "y": 1},
                                                     "goal": {"x": 57, "y": 57}})
                        good = r.status_code == 200
                    elif kind == 2:
                        r = c.post("/v1/compare", json={"map_id": sid, "start": a, "goal": b})
                        good = r.status_code == 200
                    elif kind == 3:
                        r = c.post("/v1/plan/batch", json={"map_id": sid, "algorithm": "jps",
                                                           "queries": [{"start": a, "goal": b}] * 5})
                        good = r.status_code == 200
                    elif kind == 4:
                        r = c.post("/v1/costs", json={"map_id": sid, "sources": [a, b],
                                                      "targets": r_.sample(cells, 5)})
                        good = r.status_code == 200
                    else:
                        r = c.get(f"/v1/maps/{sid}")
                        good = r.status_code == 200
                    with lock:
                        stats["valid"] += 1
                        if r.status_code == 503:
                            stats["valid_503"] += 1
                        elif r.status_code == 422 and _code(r) == "TIMEOUT":
                            stats["valid_timeouts"] += 1     # its budget, on a busy machine
                        elif not good:
                            stats["valid_failures"] += 1
                            stats["failures"].append([kind, r.status_code, r.text[:200]])

        hostile_bodies = [
            ("/v1/plan", {"map_id": sid, "start": {"x": 0, "y": 0}, "goal": {"x": 1, "y": 1},
                          "options": {"heuristic": []}}),
            ("/v1/plan", {"map_id": zid, "start": {"x": 0, "y": 0}, "goal": {"x": 0, "y": 1023},
                          "algorithm": "astar"}),            # ANSWER_TOO_LARGE
            ("/v1/costs", {"map_id": sid, "sources": cells[:600], "targets": cells[:600]}),
            ("/v1/plan", {"map": {"format": "rows", "rows": ["."], "resolution": 1e308},
                          "start": {"x": 0, "y": 0}, "goal": {"x": 0, "y": 0}}),
            ("/v1/maps/..%2F..%2Fetc", None),
        ]
        big_batch = (b'{"map_id":"x","queries":[' +
                     b",".join([b'{"start":{"x":1,"y":2},"goal":{"x":3,"y":4}}'] * 400_000) + b"]}")

        def hostile_client(k: int):
            r_ = random.Random(1000 + k)
            with httpx.Client(base_url=base, timeout=60) as c:
                while time.monotonic() < stop:
                    kind = r_.randrange(7)
                    status = None
                    try:
                        if kind == 0:
                            path, body = r_.choice(hostile_bodies)
                            r = c.get(path) if body is None else c.post(path, json=body)
                            status = r.status_code
                        elif kind == 1:
                            status = c.post("/v1/plan/batch", content=big_batch, headers={
                                "content-type": "application/json"}).status_code
                        elif kind == 2:
                            status = c.post("/v1/plan", content=bytes(r_.getrandbits(8) for _ in range(300)),
                                            headers={"content-type": "application/json"}).status_code
                        elif kind == 3:      # a body that stalls
                            _raw(port, b"POST /v1/plan HTTP/1.1\r\nHost: x\r\nContent-Type: "
                                       b"application/json\r\nContent-Length: 500\r\n\r\n{", 2.5)
                        elif kind == 4:      # an idle connection
                            _raw(port, b"", 2.5)
                        elif kind == 5:      # not HTTP
                            _raw(port, b"\x16\x03\x01garbage\r\n\r\n")
                        else:
                            status = c.post("/v1/plan/upload", files={"map": ("m.png", b"\x89PNG junk")},
                                            data={"start": "0,0", "goal": "1,1"}).status_code
                    except httpx.HTTPError:
                        status = None
                    with lock:
                        stats["hostile"] += 1
                        if status is not None and status >= 500 and status != 503:
                            stats["hostile_5xx"] += 1

        # the probe runs in a process of its own, so the clients' threads do not slow it
        probe_proc = subprocess.Popen([sys.executable, "-c", PROBE, base, str(duration)],
                                      stdout=subprocess.PIPE, text=True)
        threads = ([threading.Thread(target=valid_client, args=(k,)) for k in range(VALID_CLIENTS)]
                   + [threading.Thread(target=hostile_client, args=(k,)) for k in range(HOSTILE_CLIENTS)])
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        probe = json.loads(probe_proc.communicate(timeout=60)[0])
        lag = _histogram(httpx.get(base + "/metrics").text, "planner_event_loop_lag_seconds")
        healthy = httpx.get(base + "/healthz").status_code == 200
    times = np.array(probe["times"]) * 1000
    result = {"machine": machine(), "seconds": duration, "valid_clients": VALID_CLIENTS,
              "hostile_clients": HOSTILE_CLIENTS, **{k: v for k, v in stats.items()
                                                     if k != "failures"},
              "failures_sample": stats["failures"][:10],
              "healthz_polls": len(times), "healthz_failures": probe["failures"],
              "healthz_p50_ms": float(np.percentile(times, 50)),
              "healthz_p99_ms": float(np.percentile(times, 99)),
              "healthz_max_ms": float(times.max()), "healthy_after": healthy,
              "event_loop_lag": lag}
    md = [f"### Mixed load: {VALID_CLIENTS} valid and {HOSTILE_CLIENTS} hostile clients for "
          f"{duration:g} s", "",
          markdown_table(["valid requests", "valid 503", "valid timeouts", "valid failures",
                          "hostile requests",
                          "hostile 5xx", "/healthz polls", "/healthz failures",
                          "/healthz p50 ms", "p99 ms", "max ms"],
                         [[result["valid"], result["valid_503"], result["valid_timeouts"],
                           result["valid_failures"],
                           result["hostile"], result["hostile_5xx"], result["healthz_polls"],
                           result["healthz_failures"], result["healthz_p50_ms"],
                           result["healthz_p99_ms"], result["healthz_max_ms"]]])]
    write(Path(out), "load", result, "\n".join(md))
    shutil.rmtree(tmp, ignore_errors=True)
    return result
