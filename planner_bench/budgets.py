"""``planner bench budgets``: how long past its budget each kind of request answers, on a
real server over loopback (plans, compares, batches, cost matrices, fleets, assignment
with planning, uploads, map edits, jobs). Each request carries a budget (``timeout_ms`` or,
for a fleet, ``time_limit_ms``; an edit, the server's ``PLANNER_MAX_TIMEOUT_MS``, here
2000) that it is made to spend — large maps, long queries, many robots, map-wide polygons —
and the overrun is the wall time from sending to the last byte of the answer, less the
budget. A job's overrun is its run time on the server (``finished_at - started_at``) less
its budget; a cancelled job's lag is the time from its DELETE until the job thread has run
the next job (a trivial plan). The fleet rows are the production-readiness case: 300
robots on MovingAI's warehouse-20-40-10-2-2. Writing a 4096² map has no time budget (its
bound is its size): its wall time is reported beside the rest."""
from __future__ import annotations

import io
import shutil
import sys
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np
from PIL import Image

from planner_core.edits import MAX_EDIT_WORK
from planner_core.formats import load_map_file
from .report import machine, markdown_table, write
from .service import _free_port, _serve

WAREHOUSE = "warehouse-20-40-10-2-2"
CITY = "brc202d"


def _free_cells(movingai: Path, name: str) -> np.ndarray:
    g = load_map_file(movingai / f"{name}.map")
    return np.argwhere(~g.blocked)[:, ::-1]           # (x, y)


def _fleet_body(free: np.ndarray, n: int, seed: int, limit_ms: float) -> dict:
    rng = np.random.default_rng(seed)
    cells = free[rng.choice(len(free), 2 * n, replace=False)]
    robots = [{"id": f"r{i}", "start": {"x": int(cells[i, 0]), "y": int(cells[i, 1])},
               "goal": {"x": int(cells[n + i, 0]), "y": int(cells[n + i, 1])}}
              for i in range(n)]
    return {"map_id": f"movingai-{WAREHOUSE}", "robots": robots, "include_paths": False,
            "options": {"time_limit_ms": limit_ms, "seed": seed}}


def _cases(movingai: Path, quick: bool) -> list[tuple[str, str, float, dict]]:
    """``(case, path, budget_ms, body)`` for every timed request."""
    wh, city = _free_cells(movingai, WAREHOUSE), _free_cells(movingai, CITY)
    far = {"x": int(city[0, 0]), "y": int(city[0, 1])}, {"x": int(city[-1, 0]),
                                                          "y": int(city[-1, 1])}
    seeds = range(2 if quick else 5)
    out = []
    for limit in ((500,) if quick else (500, 2000)):
        for s in seeds:
            out.append((f"fleet 300 robots, time_limit_ms {limit}", "/v1/fleet/plan", limit,
                        _fleet_body(wh, 300, s, limit)))
    for t in (1, 5, 20):
        for _ in seeds:
            out.append((f"plan dijkstra {CITY}, timeout_ms {t}", "/v1/plan", t,
                        {"map_id": f"movingai-{CITY}", "start": far[0], "goal": far[1],
                         "algorithm": "dijkstra", "options": {"timeout_ms": t}}))
    for _ in seeds:
        out.append((f"compare 6 algorithms {CITY}, timeout_ms 20", "/v1/compare", 20,
                    {"map_id": f"movingai-{CITY}", "start": far[0], "goal": far[1],
                     "options": {"timeout_ms": 20}}))
        out.append((f"batch 200 queries {CITY}, timeout_ms 50", "/v1/plan/batch", 50,
                    {"map_id": f"movingai-{CITY}", "algorithm": "dijkstra",
                     "queries": [{"start": far[0], "goal": far[1]}] * 200,
                     "options": {"timeout_ms": 50}}))
        cells = [{"x": int(x), "y": int(y)} for x, y in city[::max(1, len(city) // 150)][:150]]
        out.append((f"costs 150 x 150 {CITY}, timeout_ms 30", "/v1/costs", 30,
                    {"map_id": f"movingai-{CITY}", "sources": cells, "targets": cells[::-1],
                     "options": {"timeout_ms": 30}}))
        robots = _fleet_body(wh, 200, 7, 300)["robots"]
        out.append(("assign 200 robots x 200 tasks and plan, time_limit_ms 300",
                    "/v1/fleet/assign", 300,
                    {"map_id": f"movingai-{WAREHOUSE}", "plan": True, "include_paths": False,
                     "robots": [{"id": r["id"], "start": r["start"]} for r in robots],
                     "tasks": [{"id": f"t{k}", "goal": r["goal"]} for k, r in enumerate(robots)],
                     "options": {"time_limit_ms": 300}}))
        out.append((f"upload {CITY} (.map) and plan dijkstra, timeout_ms 10",
                    "/v1/plan/upload", 10,
                    {"files": {"map": (f"{CITY}.map", (movingai / f"{CITY}.map").read_bytes())},
                     "data": {"start": f"{far[0]['x']},{far[0]['y']}",
                              "goal": f"{far[1]['x']},{far[1]['y']}", "algorithm": "dijkstra",
                              "options": '{"timeout_ms": 10}'}}))
    return out


#: the edit budget of the bench's server (``PLANNER_MAX_TIMEOUT_MS``)
EDIT_BUDGET_MS = 2000
BIG = 4096


def _big_png(seed: int) -> bytes:
    rng = np.random.default_rng(seed)
    img = Image.fromarray(np.where(rng.random((BIG, BIG)) < 0.2, 0, 255).astype(np.uint8))
    buf = io.BytesIO()
    img.save(buf, format="PNG", compress_level=1)
    return buf.getvalue()


def _polygons(rng, n: int, vertices: int) -> list[dict]:
    """``n`` map-wide star polygons of ``vertices`` points (cell frame)."""
    out = []
    for _ in range(n):
        a = np.sort(rng.random(vertices)) * 2 * np.pi
        r = BIG / 2 * (0.5 + 0.5 * rng.random(vertices))
        pts = np.stack([BIG / 2 + r * np.cos(a), BIG / 2 + r * np.sin(a)], 1)
        out.append({"op": "cost", "value": 3,
                    "polygon": pts.round(1).tolist()})
    return out


def _timed(c: httpx.Client, method: str, url: str, **kw) -> tuple[httpx.Response, float]:
    t0 = time.perf_counter()
    r = c.request(method, url, **kw)
    return r, (time.perf_counter() - t0) * 1000.0


def _run_row(case: str, budget: float, wall: float, r: httpx.Response) -> dict:
    code = r.json().get("error", {}).get("code") if r.status_code >= 300 else None
    return {"case": case, "budget_ms": budget, "wall_ms": wall, "overrun_ms": wall - budget,
            "status": r.status_code, "code": code, "bytes": len(r.content)}


FINISHED = ("done", "failed", "cancelled")


def _wait_job(c: httpx.Client, url: str, status: str | None = None) -> dict:
    """The job once it is finished, or (``status``) in that status."""
    while True:
        body = c.get(url).json()
        if body["status"] in FINISHED or body["status"] == status:
            return body
        time.sleep(0.005)


def _store_and_job_runs(c: httpx.Client, base: str, movingai: Path, quick: bool) -> list:
    """Writes of a 4096² map, edits that spend their budget, fleet jobs run to their
    budget, and cancelled fleet jobs."""
    runs, rng = [], np.random.default_rng(3)
    seeds = range(2 if quick else 5)
    for s in seeds:
        name = f"bench-big-{s}"
        r, wall = _timed(c, "PUT", f"{base}/v1/maps/{name}/upload",
                         files={"map": ("big.png", _big_png(s), "image/png")})
        runs.append({**_run_row(f"write a {BIG}² map (PNG upload), no time budget", 0, wall,
                                r), "overrun_ms": None})
        side = int((MAX_EDIT_WORK / 1000) ** 0.5)        # 1000 rectangles at the work cap
        at = rng.integers(0, BIG - side, (1000, 2))
        rects = [{"op": "block", "rect": {"x0": int(x), "y0": int(y), "x1": int(x + side - 1),
                                          "y1": int(y + side - 1)}} for x, y in at]
        k = MAX_EDIT_WORK // (BIG * BIG)                  # a map-wide polygon at the cap
        for case, ops in ((f"edit {BIG}²: a map-wide polygon of {k} points (the work cap)",
                           _polygons(rng, 1, k)),
                          (f"edit {BIG}²: 1000 rectangles of {side}² (the work cap)", rects)):
            r, wall = _timed(c, "PATCH", f"{base}/v1/maps/{name}", json={"operations": ops})
            runs.append(_run_row(case, EDIT_BUDGET_MS, wall, r))
        c.delete(f"{base}/v1/maps/{name}")
    wh = _free_cells(movingai, WAREHOUSE)
    tiny = {"kind": "plan", "request": {"map": {"format": "rows", "rows": ["..", ".."]},
                                         "start": {"x": 0, "y": 0}, "goal": {"x": 1, "y": 1}}}
    for s in seeds:
        limit = 500
        r = c.post(f"{base}/v1/jobs", json={"kind": "fleet_plan",
                                            "request": _fleet_body(wh, 300, s, limit)})
        job = _wait_job(c, base + r.headers["location"])
        ran = (job["finished_at"] - job["started_at"]) * 1000.0
        runs.append({"case": f"fleet job 300 robots, time_limit_ms {limit}", "budget_ms": limit,
                     "wall_ms": ran, "overrun_ms": ran - limit, "status": 200,
                     "code": None if job["status"] == "done" else job["status"], "bytes": 0})
        loc = base + c.post(f"{base}/v1/jobs", json={
            "kind": "fleet_plan", "request": _fleet_body(wh, 300, s, EDIT_BUDGET_MS)}).headers["location"]
        if _wait_job(c, loc, "running")["status"] != "running":
            raise RuntimeError(f"the fleet job to cancel did not run: {c.get(loc).text[:300]}")
        time.sleep(0.5)                               # into LaCAM's refinement
        t0 = time.perf_counter()
        c.delete(loc)
        nxt = _wait_job(c, base + c.post(f"{base}/v1/jobs", json=tiny).headers["location"])
        lag = (time.perf_counter() - t0) * 1000.0
        runs.append({"case": f"cancel a running fleet job (300 robots, time_limit_ms {EDIT_BUDGET_MS}): "
                             "DELETE until the next job is done", "budget_ms": 0,
                     "wall_ms": lag, "overrun_ms": lag, "status": 204,
                     "code": None if nxt["status"] == "done" else nxt["status"], "bytes": 0})
    return runs


def run(out: Path, movingai: Path, queries: int | None = None, quick: bool = False) -> int:
    tmp = Path(tempfile.mkdtemp(prefix="bench-budgets-"))
    port = _free_port()
    planner = shutil.which("planner")
    cmd = ([planner] if planner else [sys.executable, "-m", "planner_cli"]) + ["serve"]
    env = {"PLANNER_DATA_DIR": str(tmp / "data"), "PLANNER_PORT": str(port),
           "PLANNER_HOST": "127.0.0.1", "PLANNER_EXTRA_MAPS_DIRS": f'["{movingai}"]',
           "PLANNER_ACCESS_LOG": "false", "PLANNER_MAX_TIMEOUT_MS": str(EDIT_BUDGET_MS)}
    runs = []
    with _serve(cmd, env, port, "/readyz") as (base, _), httpx.Client(timeout=120) as c:
        for case, path, budget, body in _cases(movingai, quick):
            t0 = time.perf_counter()
            r = c.post(base + path, **(body if "files" in body else {"json": body}))
            wall = (time.perf_counter() - t0) * 1000.0
            body = r.json()
            code = body.get("error", {}).get("code") if r.status_code != 200 else None
            run_ = {"case": case, "budget_ms": budget, "wall_ms": wall,
                    "overrun_ms": wall - budget, "status": r.status_code, "code": code,
                    "bytes": len(r.content)}
            if path == "/v1/fleet/plan" and r.status_code == 200:
                # what the answer cost after the solver, per path step
                steps = sum(rob["arrival"] + 1 for rob in body["robots"])
                after = wall - body["metrics"]["planning_time_ms"]
                run_.update(steps=steps, after_solver_ms=after,
                            first_solution_ms=body["metrics"]["first_solution_ms"],
                            after_solver_us_per_step=1000.0 * after / steps)
            runs.append(run_)
            print(f"{case}: {r.status_code} {code or ''} {wall:.0f} ms", flush=True)
        for run_ in _store_and_job_runs(c, base, movingai, quick):
            runs.append(run_)
            print(f"{run_['case']}: {run_['status']} {run_['code'] or ''} "
                  f"{run_['wall_ms']:.0f} ms", flush=True)
    rows = []
    for case in dict.fromkeys(r["case"] for r in runs):
        over = np.array([r["overrun_ms"] if r["overrun_ms"] is not None else r["wall_ms"]
                         for r in runs if r["case"] == case])
        outcomes = sorted({f"{r['status']} {r['code'] or ''}".strip()
                           for r in runs if r["case"] == case})
        rows.append([case, len(over), float(np.median(over)), float(np.percentile(over, 99)),
                     float(over.max()), ", ".join(outcomes)])
    worst = max(r["overrun_ms"] for r in runs if r["overrun_ms"] is not None)
    per_step = [r["after_solver_us_per_step"] for r in runs if "after_solver_us_per_step" in r]
    md = "\n".join([
        "## Budgets: overrun past the request's budget (real server, loopback)", "",
        markdown_table(["request", "runs", "median overrun ms", "p99 ms", "max ms",
                        "answers"], rows), "",
        f"Worst overrun over every request with a budget: {worst:.0f} ms (the map write "
        "has none: its row gives its wall time; the cancel row, the lag from DELETE).", "",
        "Fleet first solutions (ms): " + ", ".join(
            f"{r['first_solution_ms']:.0f}" for r in runs if "first_solution_ms" in r) + ".",
        "",
        "Fleet answers after the solver (execution graph, answer, validation, JSON, "
        "transfer), per path step: " + (
            f"median {np.median(per_step):.1f} µs, max {max(per_step):.1f} µs "
            f"over {len(per_step)} answers." if per_step else "no fleet answer.")])
    write(out, "budgets", {"machine": machine(), "runs": runs, "worst_overrun_ms": worst}, md)
    return 0
