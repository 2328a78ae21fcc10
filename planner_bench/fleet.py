"""``planner bench fleet``: the fleet solvers on MovingAI's random-32-32-10 scenario and on
seeded random fleets in warehouse-10-20-10-2-1, beside LaCAM3 (its published figures on
this kind of machine, and the binary itself when ``LACAM3_BIN`` points to one) and
cbs-mapf from PyPI on small fleets.

Every plan is checked with the independent :func:`planner_core.fleet.validate_fleet`.
Quality is sum of loss / lower bound (the sum of each robot's own shortest distance).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from planner_core.errors import PlanningError
from planner_core.fleet import plan_fleet, validate_fleet
from planner_core.formats.movingai import parse_movingai, parse_scen
from planner_core.grid import Grid

from .report import machine, markdown_table, write

SCEN_MAP, SCEN = "random-32-32-10.map", "random-32-32-10-random-1.scen"
WAREHOUSE = "warehouse-10-20-10-2-1.map"
LARGE_WAREHOUSE = "warehouse-20-40-10-2-2.map"
#: LaCAM3's first solutions on LARGE_WAREHOUSE here (issue 23, 2 threads), seconds
LACAM3_LARGE = {2000: 20.8, 5000: 43.0, 10000: None}
#: LaCAM3 on this kind of machine (../shared/mapf-anchors.md): robots -> (first solution
#: ms with --no-star, its quality, quality after 1 s of LaCAM*)
LACAM3_SCEN = {50: (None, None, 1.010), 100: (20, 1.034, 1.034), 200: (64, 1.118, 1.115),
               300: (None, None, 1.275), 400: (211, 1.652, 1.591)}
LACAM3_WAREHOUSE = {200: 1.055, 400: 1.142}
#: seconds a baseline may take on one instance
BASELINE_LIMIT_MS = 5000.0


def scen_instance(movingai: Path, n: int) -> tuple[Grid, list]:
    grid = parse_movingai((movingai / SCEN_MAP).read_text())
    rows = parse_scen((movingai / SCEN).read_text())[:n]
    return grid, [(f"a{i}", s, g) for i, (s, g, _) in enumerate(rows)]


def warehouse_instance(movingai: Path, n: int, seed: int,
                       map_name: str = WAREHOUSE) -> tuple[Grid, list]:
    """``n`` robots with distinct random free starts and distinct random free goals."""
    grid = parse_movingai((movingai / map_name).read_text())
    free = np.argwhere(~grid.blocked)
    rng = np.random.default_rng(seed)
    s = free[rng.choice(len(free), n, replace=False)]
    g = free[rng.choice(len(free), n, replace=False)]
    return grid, [(f"a{i}", (int(a[1]), int(a[0])), (int(b[1]), int(b[0])))
                  for i, (a, b) in enumerate(zip(s, g))]


def ours(grid: Grid, robots: list, algorithm: str, **options) -> dict[str, Any]:
    t0 = time.perf_counter()
    try:
        fp = plan_fleet(grid, robots, algorithm, **options)
    except PlanningError as e:
        return {"solved": False, "error": e.code, "time_ms": (time.perf_counter() - t0) * 1e3}
    rep = validate_fleet(fp.fleet.blocked, [r[1] for r in robots], [r[2] for r in robots],
                         [fp.cells(i) for i in range(len(robots))])
    m = fp.metrics
    return {"solved": True, "valid": rep.valid, "time_ms": m.planning_time_ms,
            "first_ms": m.first_solution_ms, "soc": m.sum_of_costs, "loss": m.sum_of_loss,
            "lower_bound": m.lower_bound, "makespan": m.makespan,
            "quality": m.sum_of_loss / m.lower_bound, "optimal": m.optimal,
            "checker_agrees": (rep.sum_of_costs, rep.sum_of_loss, rep.lower_bound) == (
                m.sum_of_costs, m.sum_of_loss, m.lower_bound), **fp.stats}


def _write_scen(path: Path, map_name: str, grid: Grid, robots: list) -> None:
    lines = ["version 1"] + [f"0\t{map_name}\t{grid.width}\t{grid.height}\t{s[0]}\t{s[1]}\t"
                             f"{g[0]}\t{g[1]}\t0" for _, s, g in robots]
    path.write_text("\n".join(lines) + "\n")


def lacam3(binary: str, map_path: Path, grid: Grid, robots: list, star: bool) -> dict:
    """LaCAM3 on the same instance (a scenario file of our robots), single-threaded."""
    with tempfile.TemporaryDirectory() as tmp:
        scen, out = Path(tmp) / "fleet.scen", Path(tmp) / "result.txt"
        _write_scen(scen, map_path.name, grid, robots)
        cmd = [binary, "-m", str(map_path), "-i", str(scen), "-N", str(len(robots)),
               "-t", "1", "--no-multi-thread", "-v", "0", "-o", str(out), "-l"]
        if not star:
            cmd.append("--no-star")
        subprocess.run(cmd, check=True, capture_output=True, timeout=120)
        log = dict(line.split("=", 1) for line in out.read_text().splitlines() if "=" in line)
    if log.get("solved") != "1":
        return {"solved": False}
    return {"solved": True, "first_ms": float(log["comp_time_initial_solution"]),
            "time_ms": float(log["comp_time"]), "soc": int(log["soc"]),
            "loss": int(log["sum_of_loss"]), "lower_bound": int(log["sum_of_loss_lb"]),
            "quality": int(log["sum_of_loss"]) / int(log["sum_of_loss_lb"])}


_CBS_MAPF = r"""
import json, sys, time
from cbs_mapf.agent import Agent
from cbs_mapf.planner import Planner
spec = json.loads(sys.stdin.read())
w, h = spec["width"], spec["height"]
# cbs-mapf works in continuous units: cells 10 apart, robots of radius 4 (two conflict
# only on one cell), the grid's extent given by two corner obstacles
cell = lambda p: (10 * p[0], 10 * p[1])
obstacles = [cell(p) for p in spec["obstacles"]] + [(-5, -5), (10 * w - 5, 10 * h - 5)]
planner = Planner(10, 4, obstacles)
t0 = time.perf_counter()
out = planner.plan([cell(s) for s in spec["starts"]], [cell(g) for g in spec["goals"]],
                   assign=lambda s, g: [Agent(a, b) for a, b in zip(s, g)],
                   max_iter=2000, low_level_max_iter=5000, max_process=1)
print(json.dumps({"time_ms": (time.perf_counter() - t0) * 1000, "solved": len(out) > 0}))
"""


def cbs_mapf(grid: Grid, robots: list, timeout_s: float) -> dict:
    """cbs-mapf (pure Python CBS; 8 neighbours and vertex conflicts only: its own model, so
    only its time is comparable) in a subprocess with a wall-clock limit."""
    ys, xs = np.nonzero(grid.blocked)
    spec = {"width": grid.width, "height": grid.height,
            "obstacles": [[int(x), int(y)] for x, y in zip(xs, ys)],
            "starts": [list(r[1]) for r in robots], "goals": [list(r[2]) for r in robots]}
    try:
        r = subprocess.run([sys.executable, "-c", _CBS_MAPF], input=json.dumps(spec),
                           capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return {"solved": False, "error": f"over {timeout_s:g} s"}
    if r.returncode != 0:
        return {"solved": False, "error": r.stderr.strip().splitlines()[-1][:120]}
    res = json.loads(r.stdout)
    if not res["solved"]:
        return {"solved": False, "error": "no paths", "time_ms": res["time_ms"]}
    return {"solved": True, "time_ms": res["time_ms"]}


_MEMORY = r"""
import json, sys
from pathlib import Path
sys.path.insert(0, sys.argv[1])
from planner_bench.fleet import scen_instance, warehouse_instance
from planner_core.fleet import plan_fleet
movingai, kind, n = Path(sys.argv[2]), sys.argv[3], int(sys.argv[4])
grid, robots = scen_instance(movingai, n) if kind == "scen" else warehouse_instance(movingai, n, 0)
plan_fleet(grid, robots[:8], "lacam", time_limit_ms=30000, refine=False)  # code loaded
plan_fleet(grid, robots[:8], "lacam", time_limit_ms=300)
def status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key):
            return int(line.split()[1])
open("/proc/self/clear_refs", "w").write("5")   # the peak starts again from now
before = status("VmRSS:")
fp = plan_fleet(grid, robots, "lacam", time_limit_ms=1000)
print(json.dumps({"peak_delta_kb": status("VmHWM:") - before, "makespan": fp.metrics.makespan,
                  "robots": n, **fp.stats}))
"""


_SCALE = r"""
import json, sys, time
from pathlib import Path
sys.path.insert(0, sys.argv[1])
from planner_bench.fleet import LARGE_WAREHOUSE, warehouse_instance
from planner_core import warm
from planner_core.fleet import plan_fleet, validate_fleet
warm(["fleet"])
grid, robots = warehouse_instance(Path(sys.argv[2]), int(sys.argv[3]), 0, LARGE_WAREHOUSE)
t0 = time.perf_counter()
fp = plan_fleet(grid, robots, "lacam", time_limit_ms=60_000, refine=False,
                max_robots=len(robots))
first_s = time.perf_counter() - t0
peak_kb = next(int(x.split()[1]) for x in open("/proc/self/status") if x.startswith("VmHWM:"))
rep = validate_fleet(fp.fleet.blocked, [r[1] for r in robots], [r[2] for r in robots],
                     [fp.cells(i) for i in range(len(robots))])
print(json.dumps({"robots": len(robots), "first_s": first_s, "peak_rss_mb": peak_kb / 1024,
                  "valid": rep.valid, "quality": fp.metrics.sum_of_loss / fp.metrics.lower_bound,
                  "makespan": fp.metrics.makespan, **fp.stats}))
"""


def scale(movingai: Path, n: int) -> dict:
    """A first LaCAM solution for ``n`` robots on the large warehouse (random distinct
    starts and goals), in a fresh process: its seconds, the process's peak RSS, and the
    independent checker's verdict."""
    root = str(Path(__file__).resolve().parents[1])
    try:
        r = subprocess.run([sys.executable, "-c", _SCALE, root, str(movingai), str(n)],
                           capture_output=True, text=True, timeout=900)
    except subprocess.TimeoutExpired:
        return {"robots": n, "solved": False, "error": "over 900 s"}
    if r.returncode != 0:
        return {"robots": n, "solved": False, "error": r.stderr.strip().splitlines()[-1][:200]}
    return {"solved": True, **json.loads(r.stdout)}


def memory(movingai: Path, kind: str, n: int) -> dict:
    """Peak resident memory a 1 s LaCAM run adds (a fresh process, compiled code loaded
    first)."""
    root = str(Path(__file__).resolve().parents[1])
    r = subprocess.run([sys.executable, "-c", _MEMORY, root, str(movingai), kind, str(n)],
                       capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        raise RuntimeError(f"memory probe failed: {r.stderr[-2000:]}")
    m = json.loads(r.stdout)
    m["bytes_per_robot_step"] = m["peak_delta_kb"] * 1024 / (m["robots"] * m["makespan"])
    return m


def _cell(r: dict | None, key: str, digits: int = 3):
    if not r or not r.get("solved"):
        return "–" if not r else f"✗ {r.get('error', '')}"
    v = r.get(key)
    return v if v is None else round(v, digits)


def run(out: Path, movingai: Path, queries: int | None = None, quick: bool = False) -> int:
    del queries
    binary = os.environ.get("LACAM3_BIN")
    sizes = [50, 100] if quick else [50, 100, 200, 300, 400]
    wh_sizes = [100] if quick else [200, 400]
    small = [5, 10] if quick else [10, 15, 20]
    # compile (or load) every kernel before anything is timed
    g, rb = scen_instance(movingai, 8)
    for algo in ("lacam", "pibt", "prioritized", "cbs"):
        ours(g, rb, algo, time_limit_ms=30_000)
    results: dict[str, Any] = {"machine": machine(), "lacam3_binary": binary,
                               "scenario": [], "warehouse": [], "small": [], "memory": [],
                               "scale": []}

    def suite(grid, robots, map_path, row):
        row["lacam_first"] = ours(grid, robots, "lacam", refine=False, time_limit_ms=30_000)
        row["lacam_1s"] = ours(grid, robots, "lacam", time_limit_ms=1000)
        for algo in ("pibt", "prioritized"):
            row[algo] = ours(grid, robots, algo, time_limit_ms=BASELINE_LIMIT_MS)
        if binary:
            row["lacam3_first"] = lacam3(binary, map_path, grid, robots, star=False)
            row["lacam3_1s"] = lacam3(binary, map_path, grid, robots, star=True)
        return row

    for n in sizes:
        grid, robots = scen_instance(movingai, n)
        results["scenario"].append(suite(grid, robots, movingai / SCEN_MAP, {"robots": n}))
        print(f"scenario {n}: done", file=sys.stderr)
    for n in wh_sizes:
        grid, robots = warehouse_instance(movingai, n, 0)
        results["warehouse"].append(suite(grid, robots, movingai / WAREHOUSE,
                                          {"robots": n, "seed": 0}))
        print(f"warehouse {n}: done", file=sys.stderr)
    for n in small:
        grid, robots = scen_instance(movingai, n)
        row: dict[str, Any] = {"robots": n,
                               "cbs": ours(grid, robots, "cbs", time_limit_ms=10_000)}
        for algo in ("lacam", "pibt", "prioritized"):
            row[algo] = ours(grid, robots, algo, time_limit_ms=1000)
        row["cbs_mapf"] = cbs_mapf(grid, robots, 30 if quick else 120)
        results["small"].append(row)
        print(f"small {n}: done", file=sys.stderr)
    for kind, n in ([("scen", 100)] if quick else [("scen", 400), ("warehouse", 400)]):
        results["memory"].append({"instance": kind, **memory(movingai, kind, n)})
    for n in ([] if quick else sorted(LACAM3_LARGE)):
        results["scale"].append(scale(movingai, n))
        print(f"scale {n}: done", file=sys.stderr)

    invalid = [(k, r["robots"], s) for k in ("scenario", "warehouse", "small")
               for r in results[k] for s, v in r.items()
               if isinstance(v, dict) and v.get("solved") and not v.get("valid", True)]
    invalid += [("scale", r["robots"], "lacam") for r in results["scale"]
                if r.get("solved") and not r["valid"]]
    results["invalid"] = invalid
    write(out, "fleet", results, _markdown(results))
    return 1 if invalid else 0


def _markdown(res: dict) -> str:
    parts = [f"Machine: {res['machine']['cpu']}, {res['machine']['cores']} cores. "
             f"LaCAM3 binary: {res['lacam3_binary'] or 'not given (published figures only)'}."]
    rows = []
    for r in res["scenario"]:
        pub = LACAM3_SCEN.get(r["robots"], (None, None, None))
        l3f, l3s = r.get("lacam3_first"), r.get("lacam3_1s")
        rows.append([r["robots"], _cell(r["lacam_first"], "first_ms", 1),
                     pub[0] if l3f is None else _cell(l3f, "first_ms", 1),
                     _cell(r["lacam_first"], "quality"),
                     pub[1] if l3f is None else _cell(l3f, "quality"),
                     _cell(r["lacam_1s"], "quality"),
                     pub[2] if l3s is None else _cell(l3s, "quality"),
                     _cell(r["pibt"], "quality"), _cell(r["prioritized"], "quality")])
    parts.append("random-32-32-10, scenario 1 (first N agents); quality = sum of loss / "
                 "lower bound\n\n" + markdown_table(
                     ["robots", "lacam first (ms)", "LaCAM3 first (ms)", "lacam first q",
                      "LaCAM3 first q", "lacam after 1 s", "LaCAM3 after 1 s", "pibt q",
                      "prioritized q"], rows))
    rows = []
    for r in res["warehouse"]:
        l3f, l3s = r.get("lacam3_first"), r.get("lacam3_1s")
        rows.append([r["robots"], _cell(r["lacam_first"], "first_ms", 1),
                     None if l3f is None else _cell(l3f, "first_ms", 1),
                     _cell(r["lacam_first"], "quality"), _cell(r["lacam_1s"], "quality"),
                     LACAM3_WAREHOUSE.get(r["robots"]) if l3s is None else _cell(l3s, "quality"),
                     _cell(r["pibt"], "quality"), _cell(r["prioritized"], "quality")])
    parts.append("warehouse-10-20-10-2-1, random starts and goals (seed 0)\n\n" + markdown_table(
        ["robots", "lacam first (ms)", "LaCAM3 first (ms)", "lacam first q", "lacam after 1 s",
         "LaCAM3 after 1 s", "pibt q", "prioritized q"], rows))
    rows = [[r["robots"], _cell(r["cbs"], "soc", 0), _cell(r["cbs"], "time_ms", 1),
             _cell(r["lacam"], "soc", 0), _cell(r["pibt"], "soc", 0),
             _cell(r["prioritized"], "soc", 0), _cell(r["cbs_mapf"], "time_ms", 0)]
            for r in res["small"]]
    parts.append("small fleets (scenario 1): sum of costs, CBS optimal\n\n" + markdown_table(
        ["robots", "cbs soc", "cbs ms", "lacam soc", "pibt soc", "prioritized soc",
         "cbs-mapf ms"], rows))
    rows = [[m["instance"], m["robots"], m["makespan"], round(m["peak_delta_kb"] / 1024, 1),
             round(m["bytes_per_robot_step"], 1)] for m in res["memory"]]
    parts.append("memory of a 1 s lacam run (peak RSS added)\n\n" + markdown_table(
        ["instance", "robots", "makespan", "MB", "bytes / (robot x step)"], rows))
    rows = [[r["robots"], round(r["first_s"], 1) if r.get("solved") else f"✗ {r['error']}",
             LACAM3_LARGE[r["robots"]] or "not in 60 s", r.get("peak_rss_mb") and
             round(r["peak_rss_mb"]), r.get("quality") and round(r["quality"], 3),
             r.get("valid")] for r in res["scale"]]
    if rows:
        parts.append(f"scale: {LARGE_WAREHOUSE}, random distinct starts and goals (seed 0), "
                     "lacam's first solution in a fresh process\n\n" + markdown_table(
                         ["robots", "lacam first (s)", "LaCAM3 first (s)",
                          "peak RSS of the process (MB)", "quality", "valid"], rows))
    return "\n\n".join(parts)
