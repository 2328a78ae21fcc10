"""``planner bench service``: load on the real service, beside a minimal FastAPI + tcod
endpoint, in the same run. Both servers are started here as subprocesses (one uvicorn
worker each) and driven from this process over loopback, bounded in count and time."""
from __future__ import annotations

import io
import json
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


def all_kernels_ready(r: httpx.Response) -> bool:
    """A ``/readyz`` answer of ours once every kernel group is compiled (a peer's 200)."""
    if r.status_code != 200:
        return False
    kernels = r.json().get("kernels") if "json" in r.headers.get("content-type", "") else None
    return kernels is None or all(k["ready"] for k in kernels.values())


@contextmanager
def _serve(cmd: list[str], env: dict, port: int, ready: str, timeout_s: float = 600):
    """A server subprocess, once ``GET ready`` says so (ours: every kernel warm)."""
    proc = subprocess.Popen(cmd, env={**os.environ, **env}, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                if all_kernels_ready(httpx.get(base + ready, timeout=1)):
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


def _lua(path: str, bodies: list[str]) -> str:
    """A wrk script that POSTs the JSON ``bodies`` to ``path`` in turn."""
    items = ",\n".join("[==[" + b + "]==]" for b in bodies)
    return (f"local bodies = {{{items}}}\nlocal i = 0\n"
            "local headers = {['Content-Type'] = 'application/json'}\n"
            "request = function()\n  i = i % #bodies + 1\n"
            f"  return wrk.format('POST', '{path}', headers, bodies[i])\nend\n")


def _wrk(base: str, path: str, bodies: list[str], clients: int, seconds: float,
         tmp: Path) -> dict:
    """Throughput and latency of ``clients`` keep-alive connections for ``seconds`` (wrk,
    two threads)."""
    script = tmp / f"wrk-{abs(hash((base, path))) % 10 ** 8}.lua"
    script.write_text(_lua(path, bodies))
    out = subprocess.run(["wrk", "-t2" if clients > 1 else "-t1", f"-c{clients}",
                          f"-d{max(1, round(seconds))}s", "--latency", "-s", str(script),
                          base + path],
                         capture_output=True, text=True, timeout=seconds + 60).stdout

    def ms(text: str) -> float:
        v = float(text[:-2] if text.endswith("ms") else text[:-2] if text.endswith("us")
                  else text[:-1])
        return v if text.endswith("ms") else v / 1000 if text.endswith("us") else v * 1000

    lat = {line.split()[0]: ms(line.split()[1]) for line in out.splitlines()
           if line.strip().endswith("s") and line.strip()[:3] in ("50%", "75%", "90%", "99%")}
    reqs = int(next(line.split()[0] for line in out.splitlines() if "requests in" in line))
    non2xx = sum(int(line.split(":")[1]) for line in out.splitlines() if "Non-2xx" in line)
    rps = float(next(line.split(":")[1] for line in out.splitlines() if "Requests/sec" in line))
    return {"clients": clients, "requests": reqs, "errors": non2xx, "throughput_rps": rps,
            "p50_ms": lat.get("50%"), "p99_ms": lat.get("99%"), "seconds": seconds,
            "driver": "wrk"}


def run(out: Path, movingai: Path, queries: int | None, quick: bool) -> int:
    duration = 2.0 if quick else 6.0
    max_requests = queries or (300 if quick else 20000)
    levels = (1, 16) if quick else LEVELS
    use_wrk = shutil.which("wrk") is not None
    maps = _maps()
    pngs = {k: _png(v) for k, v in maps.items()}
    pairs = {k: _pairs(v, 500, seed=3) for k, v in maps.items()}
    tmp = Path(tempfile.mkdtemp(prefix="bench-service-"))
    (tmp / "maps").mkdir()
    for k, data in pngs.items():
        (tmp / "maps" / f"{k}.png").write_bytes(data)
    ours_port, tcod_port, bare_port = _free_port(), _free_port(), _free_port()
    planner = shutil.which("planner")
    ours_cmd = [planner] if planner else [sys.executable, "-m", "planner_cli"]
    results = {"machine": machine(), "duration_s": duration, "levels": list(levels),
               "driver": "wrk" if use_wrk else "python threads", "runs": []}
    rows = []
    ours_env = {"PLANNER_DATA_DIR": str(tmp / "data"), "PLANNER_PORT": str(ours_port),
                "PLANNER_HOST": "127.0.0.1", "PLANNER_QUEUE_LIMIT": "256"}
    peer = [sys.executable, "-m", "planner_bench.baselines"]
    with _serve(ours_cmd + ["serve"], ours_env, ours_port, "/readyz") as (ours, ours_proc), \
            _serve(peer + ["tcod", str(tmp / "maps"), str(tcod_port)], {}, tcod_port,
                   "/healthz") as (tcod, tcod_proc), \
            _serve(peer + ["bare", str(bare_port)], {}, bare_port, "/healthz") as (bare, _):
        ids = {}
        for k, data in pngs.items():
            r = httpx.post(ours + "/v1/maps", files={"map": (f"{k}.png", data)}, timeout=60)
            ids[k] = r.json()["map_id"]

        def bodies(k: str, server: str) -> list[str]:
            out_ = []
            for s_, g_ in pairs[k][:200]:
                start, goal = {"x": s_[0], "y": s_[1]}, {"x": g_[0], "y": g_[1]}
                out_.append(json.dumps(
                    {"map_id": ids[k], "algorithm": "astar", "start": start, "goal": goal}
                    if server == "ours" else {"map": k, "start": start, "goal": goal}))
            return out_

        def python_send(base_, path, bodies_):
            def send(c, i):
                return c.post(base_ + path, content=bodies_[i % len(bodies_)],
                              headers={"content-type": "application/json"}).status_code == 200
            return send

        def measure(scenario, who, base_, path, bodies_, n):
            python_send(base_, path, bodies_)(httpx.Client(timeout=60), 0)    # warm
            if use_wrk:
                r = _wrk(base_, path, bodies_, n, duration, tmp)
            else:
                r = drive(python_send(base_, path, bodies_), n, duration, max_requests)
            r.update(scenario=scenario, server=who)
            results["runs"].append(r)
            rows.append([scenario, n, who, r["requests"], r["errors"], r["throughput_rps"],
                         r["p50_ms"], r["p99_ms"]])
            return r

        for k, name in (("m64", "stored 64×64, A*"), ("m1024", "stored 1024×1024, A*")):
            for n in levels:
                measure(name, "ours", ours, "/v1/plan", bodies(k, "ours"), n)
                measure(name, "fastapi+tcod", tcod, "/plan", bodies(k, "tcod"), n)
                if k == "m64":
                    measure(name, "bare fastapi", bare, "/plan", bodies(k, "tcod"), n)

        def upload(base_, path, extra):
            def send(c, i):
                (s_, g_) = pairs["m1024"][i % 500]
                r = c.post(base_ + path, files={"map": ("m.png", pngs["m1024"])},
                           data={"start": f"{s_[0]},{s_[1]}", "goal": f"{g_[0]},{g_[1]}", **extra})
                return r.status_code == 200
            return send

        for n in levels[:2]:
            for who, send in (("ours", upload(ours, "/v1/plan/upload", {"algorithm": "astar"})),
                              ("fastapi+tcod", upload(tcod, "/plan_upload", {}))):
                send(httpx.Client(timeout=60), 0)
                r = drive(send, n, duration, min(max_requests, 200))
                r.update(scenario="1024×1024 PNG upload + A*", server=who, driver="python threads")
                results["runs"].append(r)
                rows.append([r["scenario"], n, who, r["requests"], r["errors"],
                             r["throughput_rps"], r["p50_ms"], r["p99_ms"]])
        results["peak_rss_mb"] = {"ours": _peak_rss_mb(ours_proc.pid),
                                  "fastapi+tcod": _peak_rss_mb(tcod_proc.pid)}
    shutil.rmtree(tmp, ignore_errors=True)

    def find(scenario, who, n):
        return next((r for r in results["runs"] if r["scenario"] == scenario
                     and r["server"] == who and r["clients"] == n), None)

    ratios = []
    for scenario in dict.fromkeys(r["scenario"] for r in results["runs"]):
        for n in levels:
            o, t, b = (find(scenario, w, n) for w in ("ours", "fastapi+tcod", "bare fastapi"))
            if o is None or t is None:
                continue
            ratios.append([scenario, n, o["throughput_rps"] / t["throughput_rps"],
                           None if b is None else o["throughput_rps"] / b["throughput_rps"],
                           o["p99_ms"], t["p99_ms"], None if b is None else b["p99_ms"]])
    results["ratios"] = [dict(zip(("scenario", "clients", "vs_tcod", "vs_bare", "p99_ours",
                                   "p99_tcod", "p99_bare"), r)) for r in ratios]
    md = [f"### Service load: {duration:g} s per level, one uvicorn worker each (uvloop, "
          f"httptools), clients: {results['driver']} on the same machine (they share its "
          "cores with the servers)", "",
          markdown_table(["scenario", "clients", "server", "requests", "errors",
                          "throughput (req/s)", "p50 (ms)", "p99 (ms)"], rows), "",
          markdown_table(["scenario", "clients", "throughput ours / fastapi+tcod",
                          "throughput ours / bare fastapi", "p99 ours (ms)",
                          "p99 fastapi+tcod (ms)", "p99 bare (ms)"], ratios), "",
          f"Peak RSS: ours {results['peak_rss_mb']['ours']:.0f} MB, fastapi+tcod "
          f"{results['peak_rss_mb']['fastapi+tcod']:.0f} MB"]
    write(out, "service", results, "\n".join(md))
    return 0
