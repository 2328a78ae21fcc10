"""``planner bench service``: load on the real service, beside a minimal FastAPI + tcod
endpoint, in the same run. Both servers are started here as subprocesses (one uvicorn
worker each) and driven from this process over loopback, bounded in count and time."""
from __future__ import annotations

import io
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import httpx
import numpy as np
from PIL import Image

from planner_core.grid import Grid
from .report import machine, markdown_table, write

LEVELS = (1, 16, 64)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _peak_rss_mb(pid: int) -> float:
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")


@contextmanager
def _serve(cmd: list[str], env: dict, port: int, ready: str):
    proc = subprocess.Popen(cmd, env={**os.environ, **env}, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 180
        while True:
            try:
                if httpx.get(base + ready, timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"{cmd[0]} did not start")
            time.sleep(0.2)
        yield base, proc
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()


def _maps(seed: int = 7) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {"m64": rng.random((64, 64)) < 0.2, "m1024": rng.random((1024, 1024)) < 0.2}


def _png(blocked: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.where(blocked, 0, 254).astype(np.uint8), "L").save(buf, format="PNG")
    return buf.getvalue()


def _pairs(blocked: np.ndarray, n: int, seed: int) -> list:
    sg = Grid(blocked).search_grid()
    labels = sg.components(8, False)
    ys, xs = np.nonzero(~blocked)
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        i, j = rng.integers(len(xs), size=2)
        a, b = (int(xs[i]), int(ys[i])), (int(xs[j]), int(ys[j]))
        if labels[sg.index(*a)] == labels[sg.index(*b)]:
            out.append((a, b))
    return out


def drive(send, n_clients: int, duration_s: float, max_requests: int) -> dict:
    """``n_clients`` threads, each with its own keep-alive connection, calling
    ``send(client, i)`` until the time or the request budget is spent."""
    lat, errors = [], [0]
    lock = threading.Lock()
    counter = [0]
    stop_at = time.monotonic() + duration_s

    def worker():
        with httpx.Client(timeout=60) as c:
            while time.monotonic() < stop_at:
                with lock:
                    i = counter[0]
                    counter[0] += 1
                if i >= max_requests:
                    return
                t0 = time.perf_counter()
                try:
                    ok = send(c, i)
                except httpx.HTTPError:
                    ok = False
                dt = (time.perf_counter() - t0) * 1000
                with lock:
                    lat.append(dt)
                    errors[0] += not ok
    t0 = time.monotonic()
    threads = [threading.Thread(target=worker) for _ in range(n_clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.monotonic() - t0
    a = np.array(lat) if lat else np.array([np.nan])
    return {"clients": n_clients, "requests": len(lat), "errors": errors[0],
            "throughput_rps": len(lat) / wall, "p50_ms": float(np.percentile(a, 50)),
            "p99_ms": float(np.percentile(a, 99)), "seconds": wall}


def run(out: Path, movingai: Path, queries: int | None, quick: bool) -> int:
    duration = 1.5 if quick else 6.0
    max_requests = queries or (300 if quick else 20000)
    levels = (1, 16) if quick else LEVELS
    maps = _maps()
    pngs = {k: _png(v) for k, v in maps.items()}
    pairs = {k: _pairs(v, 500, seed=3) for k, v in maps.items()}
    tmp = Path(tempfile.mkdtemp(prefix="bench-service-"))
    (tmp / "maps").mkdir()
    for k, data in pngs.items():
        (tmp / "maps" / f"{k}.png").write_bytes(data)
    ours_port, base_port = _free_port(), _free_port()
    planner = shutil.which("planner")
    ours_cmd = [planner] if planner else [sys.executable, "-m", "planner_cli"]
    results = {"machine": machine(), "duration_s": duration, "levels": list(levels), "runs": []}
    rows = []
    ours_env = {"PLANNER_DATA_DIR": str(tmp / "data"), "PLANNER_PORT": str(ours_port),
                "PLANNER_HOST": "127.0.0.1", "PLANNER_QUEUE_LIMIT": "256"}
    with _serve(ours_cmd + ["serve"], ours_env, ours_port, "/readyz") as (ours, ours_proc), \
            _serve([sys.executable, "-m", "planner_bench.tcod_baseline", str(tmp / "maps"),
                    str(base_port)], {}, base_port, "/healthz") as (base, base_proc):
        ids = {}
        for k, data in pngs.items():
            r = httpx.post(ours + "/v1/maps", files={"map": (f"{k}.png", data)}, timeout=60)
            ids[k] = r.json()["map_id"]

        def ours_stored(k):
            def send(c, i):
                (s, g) = pairs[k][i % len(pairs[k])]
                r = c.post(ours + "/v1/plan", json={
                    "map_id": ids[k], "algorithm": "astar", "start": {"x": s[0], "y": s[1]},
                    "goal": {"x": g[0], "y": g[1]}})
                return r.status_code == 200
            return send

        def base_stored(k):
            def send(c, i):
                (s, g) = pairs[k][i % len(pairs[k])]
                r = c.post(base + "/plan", json={"map": k, "start": {"x": s[0], "y": s[1]},
                                                  "goal": {"x": g[0], "y": g[1]}})
                return r.status_code == 200
            return send

        def ours_upload(c, i):
            (s, g) = pairs["m1024"][i % 500]
            r = c.post(ours + "/v1/plan", files={"map": ("m.png", pngs["m1024"])},
                       data={"start": f"{s[0]},{s[1]}", "goal": f"{g[0]},{g[1]}",
                             "algorithm": "astar"})
            return r.status_code == 200

        def base_upload(c, i):
            (s, g) = pairs["m1024"][i % 500]
            r = c.post(base + "/plan_upload", files={"map": ("m.png", pngs["m1024"])},
                       data={"start": f"{s[0]},{s[1]}", "goal": f"{g[0]},{g[1]}"})
            return r.status_code == 200

        scenarios = [("stored 64×64, A*", ours_stored("m64"), base_stored("m64")),
                     ("stored 1024×1024, A*", ours_stored("m1024"), base_stored("m1024")),
                     ("1024×1024 PNG upload + A*", ours_upload, base_upload)]
        for name, ours_send, base_send in scenarios:
            for n in levels:
                cap = max_requests if "upload" not in name else min(max_requests, 200)
                for who, send in (("ours", ours_send), ("fastapi+tcod", base_send)):
                    send(httpx.Client(timeout=60), 0)   # warm
                    r = drive(send, n, duration, cap)
                    r.update(scenario=name, server=who)
                    results["runs"].append(r)
                    rows.append([name, n, who, r["requests"], r["errors"], r["throughput_rps"],
                                 r["p50_ms"], r["p99_ms"]])
        results["peak_rss_mb"] = {"ours": _peak_rss_mb(ours_proc.pid),
                                  "fastapi+tcod": _peak_rss_mb(base_proc.pid)}
    shutil.rmtree(tmp, ignore_errors=True)
    ratios = []
    for name, _, _ in scenarios:
        for n in levels:
            o = next(r for r in results["runs"] if r["scenario"] == name and r["clients"] == n
                     and r["server"] == "ours")
            b = next(r for r in results["runs"] if r["scenario"] == name and r["clients"] == n
                     and r["server"] == "fastapi+tcod")
            ratios.append([name, n, o["throughput_rps"] / b["throughput_rps"], o["p99_ms"],
                           b["p99_ms"]])
    results["ratios"] = ratios
    md = [f"### Service load: {duration:g} s per level, one uvicorn worker each, client threads "
          "in the bench process (same machine: clients and servers share its cores)", "",
          markdown_table(["scenario", "clients", "server", "requests", "errors",
                          "throughput (req/s)", "p50 (ms)", "p99 (ms)"], rows), "",
          markdown_table(["scenario", "clients", "throughput ours / baseline", "p99 ours (ms)",
                          "p99 baseline (ms)"], ratios), "",
          f"Peak RSS: ours {results['peak_rss_mb']['ours']:.0f} MB, fastapi+tcod "
          f"{results['peak_rss_mb']['fastapi+tcod']:.0f} MB"]
    write(out, "service", results, "\n".join(md))
    return 0
