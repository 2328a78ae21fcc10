"""The core speed figures of ``planner bench peers`` beyond the per-map peer tables: the
fixed cost of a query, the JPS+ index, clearance-aware Theta*, the first plan on a newly
stored map, cost matrices on all cores, and adaptive A*'s open list.

The large map is the bundled 300×200 warehouse scaled ×5 (1500×1000 cells at 0.05 m,
1.5 Mcells): the size of Nav2's warehouse map (1674×1006), with its racks and aisles.
"""
from __future__ import annotations

import io
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np
from PIL import Image

from planner_core import Grid, plan
from planner_core.cost_matrix import cost_matrix
from planner_core.formats.image import decode_image
from planner_core.search.kernel import _NO_FLOATS, _NO_TARGETS, _grid_radix
from planner_core.search.workspace import POOL

MAPS_DIR = Path(__file__).resolve().parents[1] / "maps"
RESOLUTION = 0.05
ROBOT_RADIUS_M = 0.2


def warehouse(scale: int = 5) -> Grid:
    """The bundled warehouse, each cell ``scale`` × ``scale`` cells, at 0.05 m."""
    small = decode_image((MAPS_DIR / "warehouse-300x200.png").read_bytes())
    return Grid(np.kron(small.blocked, np.ones((scale, scale), bool)), resolution=RESOLUTION)


def free_pairs(grid: Grid, n: int, seed: int, radius: float = 0.0) -> list:
    """``n`` seeded start-goal pairs that a path joins, clear of ``radius`` cells."""
    sg = grid.search_grid(inflation_radius=radius)
    labels = sg.components(8, False)
    free = np.argwhere(~grid.blocked)
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        i, j = rng.integers(len(free), size=2)
        a, b = (int(free[i][1]), int(free[i][0])), (int(free[j][1]), int(free[j][0]))
        ia, ib = sg.index(*a), sg.index(*b)
        if a != b and not sg.blocked[ia] and labels[ia] == labels[ib]:
            out.append((a, b))
    return out


def _per_call_us(calls: dict, n: int) -> dict:
    """For each of ``calls`` (name -> function), the median over 5 rounds of the mean time
    of ``n`` calls (µs); the rounds go through every function in turn, so a pause of the
    machine falls on all of them alike."""
    for f in calls.values():
        f()
    rounds: dict = {k: [] for k in calls}
    for _ in range(5):
        for k, f in calls.items():
            t0 = time.perf_counter()
            for _ in range(n):
                f()
            rounds[k].append((time.perf_counter() - t0) / n * 1e6)
    return {k: statistics.median(v) for k, v in rounds.items()}


def fixed_cost(n: int = 20000) -> dict:
    """A plan on an empty 2×2 map, corner to corner (µs per call), and the part that is not
    Python: the compiled search alone."""
    g = Grid(np.zeros((2, 2), bool))
    calls = {a: (lambda a=a: plan(g, (0, 0), (1, 1), a))
             for a in ("astar", "jps", "jps_plus", "dijkstra")}
    sg = g.search_grid()
    s, t = sg.index(0, 0), sg.index(1, 1)
    with POOL.take(sg.blocked.shape[0]) as ws:
        args = (sg.moves(8, False), sg.cost, sg.stride, s, t, _NO_TARGETS, _NO_FLOATS, 0, 1.0,
                10 ** 9, 0.0, ws.g, ws.mark, ws.parent, ws.next_generation(), *ws.radix)
        calls["kernel_only"] = lambda: _grid_radix(*args)
        return _per_call_us(calls, n)


def index_cost(grid: Grid) -> dict:
    """Build time (ms) and size of the JPS+ table of ``grid`` (fresh search arrays)."""
    Grid(grid.blocked[:8, :8]).search_grid().jump_table()      # compiled or loaded
    fresh = Grid(grid.blocked)
    sg = fresh.search_grid()
    t0 = time.perf_counter()
    table = sg.jump_table()
    ms = (time.perf_counter() - t0) * 1000.0
    return {"build_ms": ms, "bytes": int(table.nbytes),
            "bytes_per_cell": table.nbytes / (grid.width * grid.height)}


def theta_clearance(grid: Grid, queries: int) -> dict:
    """Theta* with ``robot_radius_m`` against Theta* without, same queries (clear of the
    radius), best of 3 each; the per-query time ratios."""
    radius = ROBOT_RADIUS_M / RESOLUTION
    pairs = free_pairs(grid, queries, seed=3, radius=radius)
    plan(grid, *pairs[0], "theta_star", robot_radius_m=ROBOT_RADIUS_M, timeout_ms=120_000)
    rows = []
    for s, g in pairs:
        t = {}
        for key, opts in (("plain", {}), ("radius", {"robot_radius_m": ROBOT_RADIUS_M})):
            best = float("inf")
            for _ in range(3):
                t0 = time.perf_counter()
                r = plan(grid, s, g, "theta_star", timeout_ms=120_000, **opts)
                best = min(best, time.perf_counter() - t0)
            t[key] = (best * 1000.0, r.metrics.length)
        rows.append({"start": s, "goal": g, "plain_ms": t["plain"][0],
                     "radius_ms": t["radius"][0], "ratio": t["radius"][0] / t["plain"][0],
                     "plain_length": t["plain"][1], "radius_length": t["radius"][1]})
    ratios = [r["ratio"] for r in rows]
    return {"map": f"{grid.width}x{grid.height}", "robot_radius_m": ROBOT_RADIUS_M,
            "queries": len(rows), "median_ratio": statistics.median(ratios),
            "max_ratio": max(ratios), "rows": rows}


def cost_matrix_cores(grid: Grid, sources: int = 20, targets: int = 50) -> dict:
    """A sources × targets matrix with its rows one after another, and on a thread per
    core (the default), best of 3 each (ms)."""
    pts = [p for pair in free_pairs(grid, (sources + targets + 1) // 2, seed=9) for p in pair]
    src, tgt = pts[:sources], pts[sources:sources + targets]
    serial = lambda row, items: [row(i) for i in items]  # noqa: E731
    cost_matrix(grid, src[:1], tgt[:1])

    def best(**kw) -> float:
        ts = []
        for _ in range(3):
            t0 = time.perf_counter()
            cost_matrix(grid, src, tgt, **kw)
            ts.append((time.perf_counter() - t0) * 1000.0)
        return min(ts)
    one, all_ = best(map_rows=serial), best()
    return {"map": f"{grid.width}x{grid.height}", "sources": sources, "targets": targets,
            "cores": os.cpu_count(), "serial_ms": one, "parallel_ms": all_,
            "ratio": all_ / one}


COLD_ALGORITHMS = ("adaptive_astar", "astar", "jps_plus", "theta_star")


def _png(blocked: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.where(blocked, 0, 254).astype(np.uint8), "L").save(buf, format="PNG")
    return buf.getvalue()


def cold_first_plan(grid: Grid, repeats: int = 5) -> dict:
    """A fresh ``planner serve`` (warm-up on, as deployed): store ``grid`` by PUT, then
    each algorithm's first plan on it against the median of the next ``repeats`` (client
    wall time, ms); and the first plan with a robot radius, whose inflated arrays no store
    can build ahead for every radius."""
    from .service import _free_port, _serve
    port = _free_port()
    data = tempfile.mkdtemp(prefix="bench-cold-")
    cmd = [sys.executable, "-m", "planner_cli", "serve"]
    env = {"PLANNER_PORT": str(port), "PLANNER_HOST": "127.0.0.1", "PLANNER_DATA_DIR": data}
    pair = free_pairs(grid, 1, seed=5, radius=ROBOT_RADIUS_M / RESOLUTION)[0]
    out = {"map": f"{grid.width}x{grid.height}", "rows": []}
    t_start = time.perf_counter()
    with _serve(cmd, env, port, "/readyz") as (base, _), httpx.Client() as client:
        out["ready_s"] = time.perf_counter() - t_start
        t0 = time.perf_counter()
        r = client.put(base + "/v1/maps/hall", files={"map": ("hall.png", _png(grid.blocked))},
                      data={"resolution": str(RESOLUTION)}, timeout=300)
        r.raise_for_status()
        out["put_ms"] = (time.perf_counter() - t0) * 1000.0
        cases = [(a, {}) for a in COLD_ALGORITHMS] + \
                [("astar", {"robot_radius_m": ROBOT_RADIUS_M})]
        for algo, opts in cases:
            body = {"map_id": "hall", "start": {"x": pair[0][0], "y": pair[0][1]},
                    "goal": {"x": pair[1][0], "y": pair[1][1]}, "algorithm": algo,
                    "options": {"timeout_ms": 60_000, **opts}}
            times = []
            for _ in range(repeats + 1):
                t0 = time.perf_counter()
                resp = client.post(base + "/v1/plan", json=body, timeout=300)
                times.append((time.perf_counter() - t0) * 1000.0)
                if resp.status_code != 200:
                    raise RuntimeError(f"{algo}: {resp.text[:300]}")
            warm = statistics.median(times[1:])
            out["rows"].append({"algorithm": algo, "options": opts, "first_ms": times[0],
                                "warm_ms": warm, "ratio": times[0] / warm})
    return out


ARITY_PROBE = """
import json, statistics, sys, time
from planner_core import plan
from planner_core.formats import load_map_file
from planner_bench.queries import movingai_queries
out = {}
for name in sys.argv[2:]:
    qs = movingai_queries(__import__("pathlib").Path(sys.argv[1]) / f"{name}.map", 40, seed=2)
    plan(qs.grid, *qs.pairs[0], "adaptive_astar")
    ts, exp, lengths = [], 0, []
    for s, g in qs.pairs:
        best = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            r = plan(qs.grid, s, g, "adaptive_astar")
            best = min(best, time.perf_counter() - t0)
        ts.append(best * 1000.0)
        exp += r.metrics.expanded_nodes
        lengths.append(round(r.metrics.length, 9))
    out[name] = {"median_ms": statistics.median(ts), "total_ms": sum(ts),
                 "expanded": exp, "lengths": lengths}
print(json.dumps(out))
"""


def adaptive_queue(movingai: Path, maps: list[str]) -> dict:
    """Adaptive A* on the binary heap against a 4-ary heap (``PLANNER_HEAP_ARITY``), each
    compiled in a fresh process with its own numba cache; same queries, best of 3 each.
    Equal expansions and lengths mean the same search order."""
    runs = {}
    for arity in (2, 4):
        with tempfile.TemporaryDirectory(prefix="bench-arity-") as cache:
            env = {**os.environ, "PLANNER_HEAP_ARITY": str(arity), "NUMBA_CACHE_DIR": cache}
            r = subprocess.run([sys.executable, "-c", ARITY_PROBE, str(movingai), *maps],
                               env=env, capture_output=True, text=True, timeout=3600,
                               check=True)
            runs[arity] = json.loads(r.stdout.strip().splitlines()[-1])
    rows = []
    for name in maps:
        a, b = runs[2][name], runs[4][name]
        rows.append({"map": name, "binary_median_ms": a["median_ms"],
                     "quaternary_median_ms": b["median_ms"],
                     "total_ratio": b["total_ms"] / a["total_ms"],
                     "binary_expanded": a["expanded"], "quaternary_expanded": b["expanded"],
                     "same_order": a["expanded"] == b["expanded"] and a["lengths"] == b["lengths"]})
    return {"rows": rows}
