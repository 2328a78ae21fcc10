"""``planner bench delays INSTANCE.json``: robots that run late, through fleet sessions in
this process (the library's :class:`~planner_core.fleet.session.FleetSession`).

The same robots, errands (the instance's task file in order, the pool kept at one waiting
errand per robot) and delay draws go through four sessions:

- ``follow``: a session made with ``follow``: every tick a progress call with the
  actions finished, a step, and a progress call for GO or STOP; a robot does its next
  staged action on GO, unless it is held;
- ``lockstep``: today's default session (robots never follow): every tick a step; a robot
  does the step's first action unless it is held;
- each again with no robot ever held (``..._no_delays``).

An action takes one tick. Each tick, each robot not held already is held with chance
``--delay-rate`` for 1 to ``--delay-max`` ticks (uniform). The bench keeps the robots'
own cells and checks them itself, tick by tick: a moving robot holds the cell it leaves
and the one it enters for the tick; two robots holding one cell, or a move into an
obstacle, is counted (``overlaps``, ``blocked_moves``). The figures: errands finished,
and the ratios the issue sets (``follow`` against ``follow_no_delays`` and against
``lockstep``). With ``--progress-robots N`` it also times progress calls of an N-robot
following session, in process and over HTTP (a server over Redis started here,
:mod:`.replicas`), each robot reporting its actions.
"""
from __future__ import annotations

import json
import statistics
import time
from pathlib import Path

import httpx
import numpy as np
import orjson

from planner_core import Grid
from planner_core.budget import Deadline
from planner_core.fleet.lifelong import SessionPlanners
from planner_core.fleet.session import FleetSession, Observation
from planner_core.grid import OneMap

from .lorr import Instance, load_instance, read_map

#: (dx, dy) of a heading
STEP = ((1, 0), (0, 1), (-1, 0), (0, -1))
MODES = ("follow", "follow_no_delays", "lockstep", "lockstep_no_delays")


class _Errand:
    def __init__(self, eid: str, cells: list[dict]):
        self.id, self.cells, self.priority, self.robot = eid, cells, 0.0, None


def _refill(s: FleetSession, inst: Instance, maps, planners, added: int,
            errands: str) -> int:
    """``pool``: keep one waiting errand per robot in the pool; ``instance``: give each
    robot without an errand the next task of the file (the instance's order, as LoRR
    2023 assigns them). Returns the errands added so far."""
    if errands == "pool":
        robots = [None] * max(0, len(s.ids) - s.counts()["waiting"])
    else:
        busy = {e.robot for e in s.errands.values() if e.status in ("waiting", "assigned")
                and (e.robot is not None) and e.robot not in (s.closing or ())}
        robots = [rid for rid, e in zip(s.ids, s.errand) if e is None and rid not in busy]
    batch = []
    for k, rid in enumerate(robots, start=added):
        v = int(inst.tasks[k % len(inst.tasks)])
        e = _Errand(f"t{k}", [{"x": v % inst.cols, "y": v // inst.cols}])
        e.robot = rid
        batch.append(e)
    if batch:
        s.add_errands(batch, maps, planners)
    return added + len(batch)


def run_mode(inst: Instance, mode: str, ticks: int, rate: float, most: int, seed: int,
             rollouts: int, window: int = 3, errands: str = "pool",
             step_every: int = 1) -> dict:
    """One session of ``mode`` (:data:`MODES`) for ``ticks`` ticks, a step every
    ``step_every`` ticks (lockstep robots act on a step's tick only: only its first
    action is safe); its figures."""
    follow, delays = mode.startswith("follow"), not mode.endswith("no_delays")
    maps = OneMap(Grid(inst.blocked), inst.name)
    planners = SessionPlanners(1)
    cells = [(int(v % inst.cols), int(v // inst.cols)) for v in inst.starts]
    heads = [0] * len(cells)
    robots = [Observation(f"r{k}", {"x": x, "y": y}, None, 0) for k, (x, y) in
              enumerate(cells)]
    s = FleetSession.create(maps, inst.name, robots, window=window, rollouts=rollouts,
                            follow=follow)
    n, added = len(robots), 0
    rng = np.random.default_rng(seed)
    held = np.zeros(n, np.int64)
    done = {f"r{k}": 0 for k in range(n)}
    overlaps = blocked_moves = finished = held_ticks = 0
    step_ms, progress_ms = [], []
    for t in range(ticks):
        draws, lengths = rng.random(n), rng.integers(1, most + 1, n)
        stepping = t % step_every == 0
        if stepping:
            added = _refill(s, inst, maps, planners, added, errands)
        seen = None if follow else [Observation(f"r{k}", {"x": x, "y": y}, None, h)
                                    for k, ((x, y), h) in enumerate(zip(cells, heads))]
        if follow and stepping:     # the actions finished last tick, before the step
            s.progress(done, maps, planners)
        if stepping:
            t0 = time.perf_counter()
            answer = orjson.loads(s.step(t // step_every, seen, Deadline.after_ms(60_000),
                                         maps, planners))
            step_ms.append((time.perf_counter() - t0) * 1000)
            finished += len(answer["finished"])
        if follow:
            t0 = time.perf_counter()
            go = s.progress(done if not stepping else {}, maps, planners)["robots"]
            progress_ms.append((time.perf_counter() - t0) * 1000)
            acts = [r["action"] if r["go"] else None for r in go]
        else:
            acts = [r["actions"][0] for r in answer["robots"]] if stepping else [None] * n
        if delays:
            held = np.maximum(held - 1, 0)
            new = (held == 0) & (draws < rate)
            held[new] = lengths[new]
            held_ticks += int((held > 0).sum())
        holding: dict[tuple[int, int], int] = {}
        for k in range(n):
            a = acts[k]
            if a is None or held[k] > 0:
                a = None
            x, y = cells[k]
            holding[x, y] = holding.get((x, y), 0) + 1
            if a == "F":
                dx, dy = STEP[heads[k]]
                x, y = x + dx, y + dy
                if not (0 <= x < inst.cols and 0 <= y < inst.rows) or inst.blocked[y, x]:
                    blocked_moves += 1
                    continue
                holding[x, y] = holding.get((x, y), 0) + 1
                cells[k] = (x, y)
            elif a in ("R", "C"):
                heads[k] = (heads[k] + (1 if a == "R" else 3)) % 4
            if a is not None:
                done[f"r{k}"] += 1
        overlaps += sum(c - 1 for c in holding.values() if c > 1)
    return {"mode": mode, "robots": n, "ticks": ticks, "errands": finished,
            "held_share": held_ticks / (n * ticks), "overlaps": overlaps, "blocked_moves": blocked_moves,
            "step_ms_median": round(statistics.median(step_ms), 2),
            "progress_ms_median": round(statistics.median(progress_ms), 3)
            if progress_ms else None}


#: the map the progress calls are timed on (in the MovingAI folder)
PROGRESS_MAP = "warehouse-20-40-10-2-2.map"


def time_progress(inst: Instance, robots: int, calls: int, http: bool) -> dict:
    """Progress calls of a following session of ``robots`` robots on ``inst``'s map
    (robots and one-cell errands on random free cells), a step every 10 calls, each robot
    reporting every action it was let do: their median and p99 in process, and over HTTP
    with ``http``."""
    free = np.flatnonzero(~inst.blocked.ravel())
    rng = np.random.default_rng(0)
    pick = rng.choice(free, robots, replace=False)
    cells = [{"x": int(v % inst.cols), "y": int(v // inst.cols)} for v in pick]
    tasks = rng.choice(free, robots * 4)
    errands = [{"id": f"e{k}", "cells": [{"x": int(v % inst.cols), "y": int(v // inst.cols)}]}
               for k, v in enumerate(tasks)]
    out: dict = {"map": inst.name, "robots": robots, "calls": calls}
    maps = OneMap(Grid(inst.blocked), inst.name)
    planners = SessionPlanners(1)
    s = FleetSession.create(maps, inst.name, [Observation(f"r{k}", c, None, 0)
                                              for k, c in enumerate(cells)],
                            rollouts=1, follow=True)
    s.add_errands([_Errand(e["id"], e["cells"]) for e in errands], maps, planners)
    done = {f"r{k}": 0 for k in range(robots)}
    ms = []
    for t in range(calls):
        if t % 10 == 0:
            s.step(t // 10, None, Deadline.after_ms(60_000), maps, planners)
        t0 = time.perf_counter()
        go = s.progress(done, maps, planners)["robots"]
        ms.append((time.perf_counter() - t0) * 1000)
        for r in go:
            if r["go"]:
                done[r["id"]] += 1
    out["in_process_ms_median"] = round(statistics.median(ms), 3)
    out["in_process_ms_p99"] = round(float(np.percentile(ms, 99)), 3)
    if http:
        out.update(_over_http(inst, cells, errands, calls))
    return out


def _over_http(inst: Instance, cells: list[dict], errands: list[dict], calls: int) -> dict:
    """The same session over HTTP, a server over Redis (:class:`.replicas.Cluster`)."""
    from .replicas import Cluster
    rows = ["".join("@" if b else "." for b in row) for row in inst.blocked]
    with Cluster(1) as cluster, httpx.Client(base_url=cluster.urls[0], timeout=60) as c:
        c.put(f"/v1/maps/{inst.name}", json={"map": {"format": "rows", "rows": rows}})
        fid = c.post("/v1/fleets", json={"map_id": inst.name, "follow": True, "rollouts": 1,
                                         "robots": [{"id": f"r{k}", "cell": cell} for
                                                    k, cell in enumerate(cells)]}
                     ).json()["fleet_id"]
        for k in range(0, len(errands), 1000):
            c.post(f"/v1/fleets/{fid}/errands", json={"errands": errands[k:k + 1000]})
        done = {f"r{k}": 0 for k in range(len(cells))}
        ms = []
        for t in range(calls):
            if t % 10 == 0:
                c.post(f"/v1/fleets/{fid}/step", json={"step": t // 10}).raise_for_status()
            body = {"robots": [{"id": rid, "done": d} for rid, d in done.items()]}
            t0 = time.perf_counter()
            r = c.post(f"/v1/fleets/{fid}/progress", json=body)
            ms.append((time.perf_counter() - t0) * 1000)
            r.raise_for_status()
            for row in r.json()["robots"]:
                if row["go"]:
                    done[row["id"]] += 1
    return {"http_ms_median": round(statistics.median(ms), 3),
            "http_ms_p99": round(float(np.percentile(ms, 99)), 3)}


def run(instance: str, ticks: int, out: Path, *, rate: float = 0.05, most: int = 10,
        seed: int = 0, rollouts: int = 8, window: int = 3, step_every: int = 1,
        errands: str = "pool", progress_robots: int = 0, http: bool = True,
        movingai: Path | None = None, modes: tuple[str, ...] = MODES) -> int:
    """Every mode on ``instance``; writes ``out/delays.json`` and ``out/delays.md``.
    With ``progress_robots``, progress calls are timed on ``movingai``'s
    :data:`PROGRESS_MAP`. Exit 1 when a session let robots overlap or drive into an
    obstacle."""
    inst = load_instance(instance)
    rows = []
    for mode in modes:
        row = run_mode(inst, mode, ticks, rate, most, seed, rollouts, window, errands,
                       step_every)
        rows.append(row)
        print(json.dumps(row), flush=True)
    by = {r["mode"]: r["errands"] for r in rows}
    ratios = {}
    if by.get("follow_no_delays"):
        ratios["follow_vs_no_delays"] = round(by["follow"] / by["follow_no_delays"], 3)
    if by.get("lockstep"):
        ratios["follow_vs_lockstep"] = round(by["follow"] / by["lockstep"], 3)
    result = {"instance": inst.name, "ticks": ticks, "delay_rate": rate, "delay_max": most,
              "rollouts": rollouts, "window": window, "step_every": step_every,
              "errands": errands, "rows": rows, "ratios": ratios}
    if progress_robots:
        path = Path(movingai or ".") / PROGRESS_MAP
        big = Instance(path.stem, read_map(path), np.empty(0, np.int64), np.empty(0, np.int64),
                       1, "none", path.name)
        result["progress"] = time_progress(big, progress_robots, 300, http)
        print(json.dumps(result["progress"]), flush=True)
    out.mkdir(parents=True, exist_ok=True)
    (out / "delays.json").write_text(json.dumps(result, indent=2))
    lines = [f"{inst.name}, {ticks} ticks, a step every {step_every}, window {window}, "
             f"{errands} errands, {rate:.0%} of robots held a tick for 1-{most} ticks, "
             f"{rollouts} rollouts a step", "",
             "| session | errands | held robot-ticks | overlaps | blocked moves | "
             "step ms p50 | progress ms p50 |", "|---|---:|---:|---:|---:|---:|---:|"]
    lines += [f"| {r['mode']} | {r['errands']} | {r['held_share']:.1%} | {r['overlaps']} | "
              f"{r['blocked_moves']} | {r['step_ms_median']} | "
              f"{r['progress_ms_median'] or '–'} |" for r in rows]
    lines += ["", ", ".join(f"{k} {v}" for k, v in ratios.items())]
    if progress_robots:
        lines += ["", "progress calls: " + ", ".join(f"{k} {v}" for k, v in
                                                     result["progress"].items())]
    (out / "delays.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 1 if any(r["overlaps"] or r["blocked_moves"] for r in rows) else 0
