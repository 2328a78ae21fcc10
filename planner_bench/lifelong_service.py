"""``planner bench lifelong INSTANCE.json --service URL[,URL...]`` (or ``--session``): the
same League of Robot Runners instance driven through a fleet session, one step call per
time step: over HTTP (``/v1/fleets``, the calls going round the URLs given: replicas on
one Redis), or in this process through the library's
:class:`planner_core.fleet.session.FleetSession`, the same protocol without a server.

The instance's map is stored on the service under the instance's name; its errands come
from the task file in order, the session's pool kept at ``teamSize`` waiting errands (as
the library's ``--assigner nearest`` keeps its pool). The robots do every step's first
actions; the LoRR simulator's rules (:class:`.lorr.Simulation`) check each joint action,
so an invalid one is counted and replaced by waits, as the kit does. A step whose answer
comes later than ``--step-ms`` makes every robot wait that step. With ``--replicas N``
the bench starts Redis and N replicas itself (:mod:`.replicas`), and ``--kill-every K``
kills one with SIGKILL every K steps (it is started again at once).
"""
from __future__ import annotations

import hashlib
import sys
import time
from collections.abc import Callable
from itertools import cycle

import httpx
import numpy as np
import orjson

from planner_core import Grid
from planner_core.grid import OneMap
from planner_core.budget import Deadline
from planner_core.fleet.session import FleetSession, Observation
from planner_core.fleet.lifelong import SessionPlanners

from .lorr import Instance, Simulation, per_250

#: the step answer's action names, as the simulator's ids
ACTION_IDS = {"F": 0, "R": 1, "C": 2, "W": 3}


def _rows(inst: Instance) -> list[str]:
    return ["".join("@" if b else "." for b in row) for row in inst.blocked]


def _robots(inst: Instance, sim: Simulation) -> list[dict]:
    return [{"id": f"r{k}", "cell": {"x": int(v % inst.cols), "y": int(v // inst.cols)},
             "heading": int(h)} for k, (v, h) in enumerate(zip(sim.loc, sim.head))]


class Replicas:
    """A session over HTTP, its calls going round ``urls``; a call a replica cannot take
    (it is down, or it answers 503 or 409 while a dead replica's lease runs out) goes to
    the next one."""

    def __init__(self, urls: list[str], http: httpx.Client, patience_s: float = 60.0):
        self.urls, self.http, self.patience_s = urls, http, patience_s
        self.turn = cycle(range(len(urls)))
        self.failovers = 0
        self.conflicts = 0
        self.fid = ""

    def start(self, name: str, inst: Instance, body: dict) -> None:
        r = self.call("PUT", f"/v1/maps/{name}", {"map": {
            "format": "rows", "rows": _rows(inst), "resolution": 1.0}})
        r.raise_for_status()
        made = self.call("POST", "/v1/fleets", {"map_id": name, **body})
        made.raise_for_status()
        self.fid = made.json()["fleet_id"]

    def add_errands(self, batch: list[dict]) -> list[dict]:
        r = self.call("POST", f"/v1/fleets/{self.fid}/errands", {"errands": batch})
        r.raise_for_status()
        return r.json()["refused"]

    def step(self, body: dict) -> tuple[dict, int]:
        r = self.call("POST", f"/v1/fleets/{self.fid}/step", body)
        r.raise_for_status()
        return r.json(), len(r.content)

    def end(self) -> dict:
        final = self.call("GET", f"/v1/fleets/{self.fid}", None).json()
        self.call("DELETE", f"/v1/fleets/{self.fid}", None)
        return final

    def call(self, method: str, path: str, body: dict) -> httpx.Response:
        until = time.monotonic() + self.patience_s
        while True:
            url = self.urls[next(self.turn)]
            try:
                r = self.http.request(method, url + path, json=body)
                if r.status_code == 409:
                    self.conflicts += 1
                elif r.status_code != 503:
                    return r
            except httpx.TransportError:
                self.failovers += 1
            if time.monotonic() > until:
                raise RuntimeError(f"no replica took {method} {path} in {self.patience_s} s")
            time.sleep(0.01)


class InProcess:
    """A session in this process: the library's :class:`FleetSession`, its state written
    and read back after every change as a store would (so its figures carry that cost
    too)."""
    failovers = conflicts = 0

    def __init__(self):
        self.planners = SessionPlanners(1)
        self.state = b""

    def start(self, name: str, inst: Instance, body: dict) -> None:
        self.maps = OneMap(Grid(inst.blocked, resolution=1.0), name)
        robots = [Observation(r["id"], r.get("cell"), r.get("pose"), r.get("heading"))
                  for r in body["robots"]]
        s = FleetSession.create(self.maps, name, robots, model=body["model"],
                                window=body["window"], step_ms=body["step_ms"],
                                rollouts=body["rollouts"], vda=body.get("vda5050"))
        if s.vda is not None:
            s.vda.setdefault("version", "2.0.0")
        self.state = s.dumps()

    def add_errands(self, batch: list[dict]) -> list[dict]:
        s = FleetSession.loads(self.state)
        _, refused = s.add_errands([_Errand(e) for e in batch], self.maps, self.planners)
        self.state = s.dumps()
        return refused

    def step(self, body: dict) -> tuple[dict, int]:
        s = FleetSession.loads(self.state)
        robots = None if "robots" not in body else \
            [Observation(r["id"], r.get("cell"), r.get("pose"), r.get("heading"))
             for r in body["robots"]]
        answer = s.step(body["step"], robots, Deadline.after_ms(s.step_ms), self.maps,
                        self.planners, states=body.get("states"))
        self.state = s.dumps()
        return orjson.loads(answer), len(answer)

    def end(self) -> dict:
        s = FleetSession.loads(self.state)
        return {"step": s.next_step, "counts": s.counts(), "state_bytes": len(self.state)}


class _Errand:
    """An errand of the protocol's JSON shape, as the session takes errands."""

    def __init__(self, e: dict):
        self.id, self.cells = e["id"], e["cells"]
        self.priority, self.robot = e.get("priority", 0.0), e.get("robot")


class VdaRobots:
    """The fleet's robots as VDA 5050 vehicles: each drives to the node its last order
    update released (the step's first action) unless the step was late, and reports a
    state message with its order, its last node and its position."""

    def __init__(self, inst: Instance, map_id: str):
        self.inst, self.map_id = inst, map_id
        self.order = [""] * len(inst.starts)        # its order's id
        self.node = [0] * len(inst.starts)          # sequenceId of the node it is on
        self.base = [0] * len(inst.starts)          # its order's last released node
        self.update = [0] * len(inst.starts)        # the last orderUpdateId it took

    def take(self, orders: list[dict], moved: bool) -> None:
        for k, o in enumerate(orders):
            order = o["order"]
            if order["orderId"] != self.order[k]:   # a new order: from where it stands
                self.order[k], self.node[k] = order["orderId"], order["nodes"][0]["sequenceId"]
            self.base[k] = max(n["sequenceId"] for n in order["nodes"] if n["released"])
            self.update[k] = order["orderUpdateId"]
            if moved:
                self.node[k] = self.base[k]

    def states(self, sim: Simulation, t: int) -> list[dict]:
        rows = self.inst.rows
        return [{"headerId": t, "timestamp": "2026-01-01T00:00:00.00Z", "version": "2.0.0",
                 "manufacturer": "planner-bench", "serialNumber": f"r{k}",
                 "orderId": self.order[k], "orderUpdateId": self.update[k],
                 "lastNodeId": f"{self.order[k]}-n{self.node[k] // 2}" if self.order[k] else "",
                 "lastNodeSequenceId": self.node[k], "nodeStates": [], "edgeStates": [],
                 "agvPosition": {"x": v % self.inst.cols + 0.5, "y": rows - v // self.inst.cols
                                 - 0.5, "theta": -float(h) * np.pi / 2, "mapId": self.map_id,
                                 "positionInitialized": True},
                 "driving": self.node[k] != self.base[k], "actionStates": [],
                 "batteryState": {"batteryCharge": 80.0, "charging": False},
                 "operatingMode": "AUTOMATIC", "errors": [],
                 "safetyState": {"eStop": "NONE", "fieldViolation": False}}
                for k, (v, h) in enumerate(zip(sim.loc.tolist(), sim.head.tolist()))]


def drive(inst: Instance, steps: int, step_ms: float, urls: list[str] | None,
          window: int = 3, progress: bool = False, api_key: str | None = None,
          before_step: Callable[[int], None] | None = None,
          vda: bool = False, rollouts: int = 0) -> tuple[Simulation, dict]:
    """Run ``steps`` steps through a session over HTTP (``urls``) or in this process
    (``urls`` None); returns the simulation (positions, validity) and the figures: errands
    finished by the session, step times (the whole call, ms), late steps, a digest of
    every action answered (equal in runs that planned alike), and what the replicas did
    (``before_step(t)`` may kill one). With ``vda`` the session answers VDA 5050 order
    updates and the robots report VDA 5050 state messages (:class:`VdaRobots`);
    ``rollouts``: the session's per step (0: as many as the budget allows).
    """
    headers = {"X-API-Key": api_key} if api_key else {}
    http = httpx.Client(headers=headers, timeout=max(30.0, 4 * step_ms / 1000.0))
    fleet = InProcess() if urls is None else Replicas(urls, http)
    name = f"lorr-{inst.name}".lower()[:60]
    sim = Simulation(inst, assigner=lambda *a: [])
    fleet.start(name, inst, {"model": "rotation", "robots": _robots(inst, sim),
                             "step_ms": step_ms, "window": window, "rollouts": rollouts,
                             **({"vda5050": {"manufacturer": "planner-bench"}}
                                if vda else {})})
    pool_size, added, gone, finished = len(inst.starts), 0, 0, 0   # gone: taken or refused
    endless = inst.strategy == "roundrobin"
    times, late, answered, sizes, per_step = [], 0, set(), [], []
    digest = hashlib.sha256()        # of every answered action: runs that planned alike
    agvs = VdaRobots(inst, name) if vda else None
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=steps, unit="step", file=sys.stderr)
    for t in range(steps):
        if before_step is not None:
            before_step(t)
        want = pool_size - (added - gone)
        if want > 0 and (endless or added < len(inst.tasks)):
            batch = []
            for k in range(added, added + want if endless else min(added + want,
                                                                     len(inst.tasks))):
                v = int(inst.tasks[k % len(inst.tasks)])
                batch.append({"id": f"t{k}", "cells": [{"x": v % inst.cols,
                                                        "y": v // inst.cols}]})
            refused = fleet.add_errands(batch)
            added += len(batch)
            # a retry after a replica died may find its errands in already: not gone
            gone += sum(1 for e in refused
                        if e["error"]["details"].get("reason") != "duplicate")
        t0 = time.perf_counter()
        seen = {"states": agvs.states(sim, t)} if vda else {"robots": _robots(inst, sim)}
        body, size = fleet.step({"step": t, **seen})
        ms = (time.perf_counter() - t0) * 1000.0
        answered.add(body["step"])
        times.append(ms)
        sim.planner_times.append(ms / 1000.0)
        finished += len(body["finished"])
        per_step.append(len(body["finished"]))
        gone += len(body["assigned"])
        actions = np.array([ACTION_IDS[row["actions"][0]] for row in body["robots"]])
        for row in body["robots"]:
            digest.update(" ".join(row["actions"]).encode() + b";")
        late += ms > step_ms
        sizes.append(size)
        if vda:
            agvs.take(body["orders"], moved=ms <= step_ms)
        sim.step(None if ms > step_ms else actions)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(errands=finished, per_step=f"{finished / (t + 1):.2f}",
                            ms=f"{ms:.0f}")
    if bar is not None:
        bar.close()
    final = fleet.end()
    a = np.array(times)
    return sim, {"steps": steps, "errands": finished,
                 "errands_per_250_steps": per_250(per_step), "step_ms_budget": step_ms,
                 "step_ms_median": float(np.median(a)),
                 "step_ms_p99": float(np.percentile(a, 99)), "step_ms_max": float(a.max()),
                 "answer_bytes_median": float(np.median(sizes)), "vda5050": vda,
                 "late_steps": int(late), "replicas": len(urls or ()), "window": window,
                 "calls_refused_409": fleet.conflicts, "failovers": fleet.failovers,
                 # every step answered once under its own number, and the session took
                 # exactly as many: none lost, none applied twice
                 "lost_steps": steps - len(answered), "session_steps": final["step"],
                 "session_errands_done": final["counts"]["done"],
                 "actions_sha256": digest.hexdigest()[:16], "rollouts": rollouts,
                 "state_bytes_per_robot": final["state_bytes"] / len(inst.starts)}
