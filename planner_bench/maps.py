"""``planner bench maps``: what a live edit costs, and how soon another replica plans on it.

1. In the library: an edit of a few cells on a large map (the search arrays patched around
   it) against building them again from scratch, on the same machine in the same run.
2. Two ``planner serve`` replicas on one real Redis (Debian's ``redis-server``, started
   here): a PATCH of a few cells on a stored 1024×1024 map on one replica, then the other
   replica's very next plan, which must go around the new cells; the time from the PATCH's
   answer to that plan's, and whether the other replica had to decode the map again.
"""
from __future__ import annotations

import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np

from planner_core import Grid, plan
from planner_core.edits import apply_operations, parse_operations

from .report import machine, markdown_table, write
from .service import _free_port, _serve

WALL = 3


def _edit_costs(sizes: list[int]) -> list[dict]:
    rows = []
    rng = np.random.default_rng(5)
    for n in sizes:
        g = Grid(rng.random((n, n)) < 0.2)
        g.blocked[0, :] = g.blocked[-1, :] = False
        plan(g, (0, 0), (n - 1, n - 1), "astar")            # search arrays and move masks
        ops = parse_operations([{"op": "block", "rect": {"x0": n // 3, "y0": n // 3,
                                                         "x1": n // 3 + 4, "y1": n // 3 + 2}}])
        edit, rebuild = [], []
        for _ in range(5):
            t = time.perf_counter()
            e = apply_operations(g, ops)
            edit.append(time.perf_counter() - t)
        for _ in range(3):
            t = time.perf_counter()
            fresh = Grid(e.blocked)
            fresh.search_grid().moves(8, False)
            rebuild.append(time.perf_counter() - t)
        rows.append({"size": n, "edited_cells": 15,
                     "edit_ms": statistics.median(edit) * 1000,
                     "rebuild_ms": statistics.median(rebuild) * 1000})
    return rows


def _misses(base: str) -> float:
    text = httpx.get(base + "/metrics").text
    m = re.search(r"^planner_map_cache_misses_total (\S+)$", text, re.M)
    return float(m.group(1)) if m else float("nan")


def _replicas(rounds: int) -> dict | None:
    exe = shutil.which("redis-server")
    if exe is None:
        print("redis-server is not installed: the two-replica part is skipped",
              file=sys.stderr)
        return None
    tmp = Path(tempfile.mkdtemp(prefix="bench-maps-"))
    port = _free_port()
    redis = subprocess.Popen([exe, "--port", str(port), "--bind", "127.0.0.1", "--dir",
                              str(tmp), "--appendonly", "yes", "--appendfsync", "always",
                              "--save", ""], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    planner = shutil.which("planner")
    cmd = ([planner] if planner else [sys.executable, "-m", "planner_cli"]) + ["serve"]
    url = f"redis://127.0.0.1:{port}/0"
    pa, pb = _free_port(), _free_port()
    env = lambda p, d: {"PLANNER_PORT": str(p), "PLANNER_HOST": "127.0.0.1",  # noqa: E731
                        "PLANNER_DATA_DIR": str(tmp / d), "PLANNER_STORE_URL": url}
    try:
        with _serve(cmd, env(pa, "a"), pa, "/readyz") as (a, _), \
                _serve(cmd, env(pb, "b"), pb, "/readyz") as (b, _):
            n = 1024
            rows = ["." * n] * n
            put = httpx.put(a + "/v1/maps/hall", json={"map": {"format": "rows", "rows": rows}},
                            timeout=120)
            put.raise_for_status()
            q = {"map_id": "hall", "start": {"x": 100, "y": 512}, "goal": {"x": 900, "y": 512},
                 "algorithm": "astar"}
            first = time.perf_counter()
            straight = httpx.post(b + "/v1/plan", json=q, timeout=60).json()["metrics"]["length"]
            first_ms = (time.perf_counter() - first) * 1000
            visible, patch_ms, steady = [], [], []
            misses_before = _misses(b)
            for k in range(rounds):
                op = "block" if k % 2 == 0 else "clear"
                t0 = time.perf_counter()
                r = httpx.patch(a + "/v1/maps/hall", json={"operations": [
                    {"op": op, "rect": {"x0": 500, "y0": 511, "x1": 500 + WALL - 1, "y1": 513}}]},
                    timeout=60)
                r.raise_for_status()
                t1 = time.perf_counter()
                seen = httpx.post(b + "/v1/plan", json=q, timeout=60).json()
                t2 = time.perf_counter()
                assert seen["map_version"] == f"hall@{r.json()['version']}", seen
                assert (seen["metrics"]["length"] > straight) == (op == "block"), seen
                again = time.perf_counter()
                httpx.post(b + "/v1/plan", json=q, timeout=60)
                steady.append((time.perf_counter() - again) * 1000)
                patch_ms.append((t1 - t0) * 1000)
                visible.append((t2 - t1) * 1000)
            return {"map": f"{n}x{n}", "rounds": rounds, "first_plan_ms": first_ms,
                    "patch_ms_median": statistics.median(patch_ms),
                    "visible_ms_median": statistics.median(visible),
                    "visible_ms_max": max(visible),
                    "plan_ms_median": statistics.median(steady),
                    "decodes_on_b": _misses(b) - misses_before}
    finally:
        redis.terminate()
        redis.wait(20)
        shutil.rmtree(tmp, ignore_errors=True)


def run(out: Path, movingai: Path, queries: int | None = None, quick: bool = False) -> int:
    del movingai, queries
    edits = _edit_costs([1024] if quick else [1024, 4096])
    replicas = _replicas(4 if quick else 10)
    data = {"machine": machine(), "edits": edits, "replicas": replicas}
    md = ["### A live edit: patched search arrays against a rebuild (median, ms)", "",
          markdown_table(["map", "cells edited", "edit (patched)", "rebuild from scratch",
                          "rebuild / edit"],
                         [[f"{r['size']}×{r['size']}", r["edited_cells"], r["edit_ms"],
                           r["rebuild_ms"], r["rebuild_ms"] / r["edit_ms"]] for r in edits])]
    if replicas:
        md += ["", "### A PATCH on replica A, the next plan on replica B (one Redis)", "",
               markdown_table(["map", "rounds", "PATCH on A (ms)", "A's answer → B's plan "
                               "seeing it, median (ms)", "max (ms)", "B's plan otherwise (ms)",
                               "decodes on B"],
                              [[replicas["map"], replicas["rounds"], replicas["patch_ms_median"],
                                replicas["visible_ms_median"], replicas["visible_ms_max"],
                                replicas["plan_ms_median"], replicas["decodes_on_b"]]])]
    write(out, "maps", data, "\n".join(md))
    return 0 if replicas is None or replicas["visible_ms_max"] < 1000 else 1
