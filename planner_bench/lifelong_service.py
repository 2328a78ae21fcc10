"""``planner bench lifelong INSTANCE.json --service URL[,URL...]``: the same League of
Robot Runners instance driven over HTTP through a fleet session (``/v1/fleets``), one step
call per time step, the calls going round the URLs given (replicas on one Redis).

The instance's map is stored on the service under the instance's name; its errands come
from the task file in order, the session's pool kept at ``teamSize`` waiting errands (as
the library's ``--assigner nearest`` keeps its pool). The robots do every step's first
actions; the LoRR simulator's rules (:class:`.lorr.Simulation`) check each joint action,
so an invalid one is counted and replaced by waits, as the kit does. A step whose answer
comes later than ``--step-ms`` makes every robot wait that step.
"""
from __future__ import annotations

import sys
import time
from itertools import cycle

import httpx
import numpy as np

from .lorr import Instance, Simulation

#: the step answer's action names, as the simulator's ids
ACTION_IDS = {"F": 0, "R": 1, "C": 2, "W": 3}


def _rows(inst: Instance) -> list[str]:
    return ["".join("@" if b else "." for b in row) for row in inst.blocked]


def _robots(inst: Instance, sim: Simulation) -> list[dict]:
    return [{"id": f"r{k}", "cell": {"x": int(v % inst.cols), "y": int(v // inst.cols)},
             "heading": int(h)} for k, (v, h) in enumerate(zip(sim.loc, sim.head))]


def drive(inst: Instance, steps: int, step_ms: float, urls: list[str], window: int = 3,
          progress: bool = False, api_key: str | None = None) -> tuple[Simulation, dict]:
    """Run ``steps`` steps over HTTP; returns the simulation (positions, validity) and the
    figures: errands finished by the service, step times (the whole HTTP call, ms), late
    and refused steps."""
    headers = {"X-API-Key": api_key} if api_key else {}
    http = httpx.Client(headers=headers, timeout=max(30.0, 4 * step_ms / 1000.0))
    base = urls[0]
    name = f"lorr-{inst.name}".lower()[:60]
    r = http.put(f"{base}/v1/maps/{name}", json={"map": {"format": "rows",
                                                         "rows": _rows(inst)}})
    r.raise_for_status()
    sim = Simulation(inst, assigner=lambda *a: [])
    made = http.post(f"{base}/v1/fleets", json={"map_id": name, "model": "rotation",
                                                "robots": _robots(inst, sim),
                                                "step_ms": step_ms, "window": window})
    made.raise_for_status()
    fid = made.json()["fleet_id"]
    pool_size, added, gone, finished = len(inst.starts), 0, 0, 0   # gone: taken or refused
    endless = inst.strategy == "roundrobin"
    times, late, conflicts = [], 0, 0
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=steps, unit="step", file=sys.stderr)
    targets = cycle(urls)
    for t in range(steps):
        want = pool_size - (added - gone)
        if want > 0 and (endless or added < len(inst.tasks)):
            batch = []
            for k in range(added, added + want if endless else min(added + want,
                                                                     len(inst.tasks))):
                v = int(inst.tasks[k % len(inst.tasks)])
                batch.append({"id": f"t{k}", "cells": [{"x": v % inst.cols,
                                                        "y": v // inst.cols}]})
            r = http.post(f"{base}/v1/fleets/{fid}/errands", json={"errands": batch})
            r.raise_for_status()
            added += len(batch)
            gone += len(r.json()["refused"])
        t0 = time.perf_counter()
        while True:
            r = http.post(f"{next(targets)}/v1/fleets/{fid}/step",
                          json={"step": t, "robots": _robots(inst, sim)})
            if r.status_code != 409:
                break
            conflicts += 1                               # a replica's lease: try again
        ms = (time.perf_counter() - t0) * 1000.0
        r.raise_for_status()
        body = r.json()
        times.append(ms)
        sim.planner_times.append(ms / 1000.0)
        finished += len(body["finished"])
        gone += len(body["assigned"])
        actions = np.array([ACTION_IDS[row["actions"][0]] for row in body["robots"]])
        late += ms > step_ms
        sim.step(None if ms > step_ms else actions)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(errands=finished, per_step=f"{finished / (t + 1):.2f}",
                            ms=f"{ms:.0f}")
    if bar is not None:
        bar.close()
    http.delete(f"{base}/v1/fleets/{fid}")
    a = np.array(times)
    return sim, {"steps": steps, "errands": finished, "step_ms_budget": step_ms,
                 "step_ms_median": float(np.median(a)),
                 "step_ms_p99": float(np.percentile(a, 99)), "step_ms_max": float(a.max()),
                 "late_steps": int(late), "step_conflicts_retried": conflicts,
                 "replicas": len(urls), "window": window}

