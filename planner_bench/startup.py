"""``planner bench startup``: how long a fresh install takes to be ready. ``planner serve``
is started with an empty numba cache (a new ``NUMBA_CACHE_DIR``, as after ``pip install``),
then again on the cache the first start filled (a restart). Each time: seconds to the
first ``/readyz`` 200 (the grid kernels), to every kernel group ready, and what the
README's first request answers the moment ``/readyz`` is 200 (200, never TIMEOUT), and
what a request for a group still compiling answers (503 NOT_READY)."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

from .report import machine, markdown_table, write
from .service import _free_port

FIRST = {"map_id": "paper-maze-60", "start": {"x": 1, "y": 1}, "goal": {"x": 57, "y": 57},
         "algorithm": "adaptive_astar"}
LATE = {**FIRST, "algorithm": "bidirectional_astar"}


def _start(cache: Path, data: Path) -> dict:
    port = _free_port()
    planner = shutil.which("planner")
    cmd = ([planner] if planner else [sys.executable, "-m", "planner_cli"]) + ["serve"]
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PLANNER_DATA_DIR": str(data),
           "PLANNER_PORT": str(port), "PLANNER_HOST": "127.0.0.1", "PLANNER_ACCESS_LOG": "false"}
    base = f"http://127.0.0.1:{port}"
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    row: dict = {}
    try:
        while time.perf_counter() - t0 < 900:
            try:
                r = httpx.get(base + "/readyz", timeout=2)
            except httpx.HTTPError:
                time.sleep(0.1)
                continue
            if r.status_code == 200 and "ready_s" not in row:
                row["ready_s"] = time.perf_counter() - t0
                first = httpx.post(base + "/v1/plan", json=FIRST, timeout=60)
                row["first_request"] = first.status_code
                late = httpx.post(base + "/v1/plan", json=LATE, timeout=60)
                row["late_group_request"] = (f"{late.status_code} "
                                             f"{late.json().get('error', {}).get('code', '')}")
            if r.status_code == 200 and all(k["ready"] for k in r.json()["kernels"].values()):
                row["all_kernels_s"] = time.perf_counter() - t0
                row["groups_s"] = {g: k["seconds"] for g, k in r.json()["kernels"].items()}
                break
            time.sleep(0.1)
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(60)
    return row


def run(out: Path, movingai: Path, queries: int | None = None, quick: bool = False) -> int:
    tmp = Path(tempfile.mkdtemp(prefix="bench-startup-"))
    cache = tmp / "numba-cache"
    rows, runs = [], {}
    for kind in ("fresh install (empty numba cache)", "restart (cache filled)"):
        r = _start(cache, tmp / "data")
        runs[kind] = r
        rows.append([kind, r.get("ready_s"), r.get("all_kernels_s"), r.get("first_request"),
                     r.get("late_group_request")])
        print(kind, r, flush=True)
    groups = runs["fresh install (empty numba cache)"].get("groups_s", {})
    md = "\n".join([
        "## Start-up: `planner serve` to `/readyz` 200", "",
        markdown_table(["start", "readyz 200 (s)", "every kernel (s)",
                        "README's first plan at readyz", "bidirectional_astar at readyz"],
                       rows), "",
        "Time the server spent on each kernel group on the fresh start (s, in order; its "
        "warm-up's child process compiles them into numba's cache, the server loads them "
        "from there): " +
        ", ".join(f"{g} {s}" for g, s in groups.items()) + "."])
    write(out, "startup", {"machine": machine(), "runs": runs}, md)
    shutil.rmtree(tmp, ignore_errors=True)
    return 0
