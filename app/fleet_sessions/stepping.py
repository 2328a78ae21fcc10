"""What a fleet session does: take robots and errands, check observations, advance
errands, assign them, and plan the next commands with the lifelong planner
(:class:`planner_core.fleet.lifelong.LifelongPlanner`).

Every step answer is safe under delays: the planner never lets a robot follow another
(``follow=False``), so whichever robots fail to do their first action and wait instead,
the others never share a cell or swap with them. ``actions[0]`` is what each robot does
now; the rest of its list is the window the planner chose (each joint action legal after
the one before, if every robot did its part). Every step plans afresh from what the robots
report (``replan``): the window is answered, not followed, and its random draws start
from the step's number, so that whichever replica serves a step plans it as another would
(and exactly as another would with a fixed number of rollouts, :attr:`Session.rollouts`).

An errand is a sequence of cells (pick, then drop). Its robot's goal is its next cell; the
robot visits them in order, and the errand is done at the step its robot is observed on
the last one. Errands wait in a pool; each step the robots without one take errands from
it: those naming the robot first, then the pool's first :data:`MAX_CHOICE` errands (by
priority, then age), matched at least total true distance, errands that waited
:data:`planner_core.fleet.errands.MAX_WAIT` steps first, one robot at a time bound for a
cell (:func:`planner_core.fleet.errands.assign_nearest`).
"""
from __future__ import annotations

import threading
import time
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from planner_core.errors import InvalidRequest
from planner_core.fleet.errands import assign_nearest, open_errands
from planner_core.fleet.goal_tables import bytes_needed
from planner_core.fleet.graph import fleet_grid
from planner_core.fleet.lifelong import TIMED_OUT, LifelongPlanner
from planner_core.fleet.models import ACTIONS, MODELS
from planner_core.grid import Grid

from . import orders
from .state import Session

#: rollout steps the planner looks ahead (at least the window)
HORIZON = 5
#: robots and pool errands one step's assignment matches at most (the rest wait a step:
#: a 10,000-robot session's first steps hand errands out 256 robots at a time, each
#: choosing among the pool's 512 first errands)
MAX_MATCH, MAX_CHOICE = 256, 512
#: the share of what is left of a step's budget its matching may spend (building the
#: errands' distance tables); errands without one by then wait for the next step
ASSIGN_SHARE = 0.3


class ObservationConflict(InvalidRequest):
    """Observed robot states that cannot all be true (answered 422, the session
    unchanged)."""
    code = "OBSERVATION_CONFLICT"


@dataclass
class Runtime:
    """What a replica keeps for a session on one map version: the planner (its distance
    tables) and the map's connected regions."""
    planner: LifelongPlanner
    regions: np.ndarray
    lock: threading.Lock


class Runtimes:
    """Planners by ``(session id, map version, kept cells)``, the least recently used
    dropped past ``size``; each session's is made on the first step a replica serves."""

    def __init__(self, size: int, table_bytes: int):
        self.size, self.table_bytes = size, table_bytes
        self._items: OrderedDict[tuple[str, str], Runtime] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, fid: str, version: str, grid: Grid, model: str, window: int,
            robots: int, kept: tuple[tuple[int, int], ...] = (),
            rollouts: int = 0) -> Runtime:
        """``kept``: cells taken as free (:attr:`Session.kept`); ``rollouts``: the
        planner's per step (:attr:`Session.rollouts`)."""
        key = (fid, version, kept)
        with self._lock:
            rt = self._items.get(key)
            if rt is not None:
                self._items.move_to_end(key)
                return rt
        fg = fleet_grid(grid, kept=kept)
        check_tables(fg.size, robots, self.table_bytes)
        regions, _ = ndimage.label(~fg.blocked)
        planner = LifelongPlanner(fg, robots, model, follow=False,
                                  table_bytes=self.table_bytes,
                                  horizon=max(HORIZON, window), window=window, replan=True,
                                  rollouts=rollouts)
        rt = Runtime(planner, regions, threading.Lock())
        with self._lock:
            for k in [k for k in self._items if k[0] == fid]:
                del self._items[k]                     # the session's older versions
            self._items[key] = rt
            while len(self._items) > self.size:
                self._items.popitem(last=False)
        return rt

    def drop(self, fid: str) -> None:
        with self._lock:
            for k in [k for k in self._items if k[0] == fid]:
                del self._items[k]


def check_tables(vertices: int, robots: int, table_bytes: int) -> None:
    """INVALID_REQUEST unless a distance table per robot fits ``table_bytes``
    (:func:`planner_core.fleet.goal_tables.bytes_needed`)."""
    need = bytes_needed(vertices, robots)
    if need > table_bytes:
        raise InvalidRequest(
            f"{robots} robots on {vertices} free cells need {need} bytes of distance "
            f"tables, more than the {table_bytes} a session may hold "
            "(PLANNER_FLEET_TABLE_BYTES): fewer robots, or a smaller map",
            {"robots": robots, "cells": vertices, "bytes": need, "max_bytes": table_bytes})


def heading_of(theta: float) -> int:
    """The heading (0 east, 1 south, 2 west, 3 north) nearest an angle (radians,
    counter-clockwise from the map's +x column axis: a map-frame angle less the map's
    yaw)."""
    return int(-round(theta / (np.pi / 2))) % 4


def check_observations(blocked: np.ndarray, ids: list[str], prev: list[list[int]],
                       prev_heads: list[int], cells: np.ndarray, heads: np.ndarray,
                       rotation: bool) -> None:
    """OBSERVATION_CONFLICT naming the robots when states cannot all be true: a robot off
    the free cells, two on one cell, or a jump (more than one cell, or a half turn, since
    the last step)."""
    h, w = blocked.shape
    x, y = cells[:, 0], cells[:, 1]
    inside = (x >= 0) & (y >= 0) & (x < w) & (y < h)
    off = ~inside
    off[inside] = blocked[y[inside], x[inside]]
    if off.any():
        bad = [ids[i] for i in np.flatnonzero(off)[:20]]
        raise ObservationConflict(f"robot(s) {', '.join(bad)} observed off the free cells",
                                  {"robots": bad, "reason": "blocked"})
    flat = y * w + x
    order = np.argsort(flat, kind="stable")
    same = np.flatnonzero(flat[order][1:] == flat[order][:-1])
    if len(same):
        a, b = ids[order[same[0]]], ids[order[same[0] + 1]]
        raise ObservationConflict(f"robots {a} and {b} observed on one cell",
                                  {"robots": [a, b], "reason": "shared_cell",
                                   "cell": {"x": int(x[order[same[0]]]),
                                            "y": int(y[order[same[0]]])}})
    before = np.asarray(prev, np.int64).reshape(-1, 2)
    jump = np.abs(cells - before).sum(axis=1) > 1
    if rotation:
        jump |= (np.asarray(heads) - np.asarray(prev_heads)) % 4 == 2
    if jump.any():
        bad = [ids[i] for i in np.flatnonzero(jump)[:20]]
        raise ObservationConflict(f"robot(s) {', '.join(bad)} moved further than one step "
                                  "allows since the last step", {"robots": bad,
                                                                 "reason": "jump"})


def reachable(rt: Runtime, cells: list[tuple[int, int]],
              robots: np.ndarray) -> str | None:
    """Why an errand's cells cannot be reached (None: they can): a cell off the free
    cells, or cells apart from each other or from every robot."""
    h, w = rt.regions.shape
    marks = set()
    for x, y in cells:
        if not (0 <= x < w and 0 <= y < h) or rt.regions[y, x] == 0:
            return f"cell {(x, y)} is blocked or outside the map"
        marks.add(int(rt.regions[y, x]))
    if len(marks) > 1:
        return "its cells are not connected to each other"
    if not (rt.regions[robots[:, 1], robots[:, 0]] == marks.pop()).any():
        return "no robot can reach its cells"
    return None


def step_session(session: Session, rt: Runtime, cells: np.ndarray, heads: np.ndarray,
                 deadline: float, grid: Grid) -> dict:
    """Advance ``session`` by one step from the observed ``cells`` (``(n, 2)`` x, y) and
    ``heads``: errands progress and end, free robots take errands, and the planner gives
    each robot its actions with what is left before ``deadline`` (a perf_counter value);
    a session with VDA 5050 orders holds robots to their released moves and answers
    each robot's order update too (:mod:`.orders`). Returns the step's answer (the
    protocol's JSON shape)."""
    t = session.step
    planner = rt.planner
    vertex = planner.vertices(cells)
    fixed, renew = orders.held(session, planner, vertex, cells, heads) \
        if session.vda is not None else (None, [])
    finished = []
    for i, eid in enumerate(session.errand):
        if eid is None:
            continue
        e = session.errands[eid]
        nxt = e["cells"][e["next"]]
        if cells[i, 0] == nxt[0] and cells[i, 1] == nxt[1]:
            e["next"] += 1
            if e["next"] == len(e["cells"]):
                session.end(eid, "done")
                finished.append({"errand": eid, "robot": session.ids[i], "step": t})
    assigned = _assign(session, planner, vertex, t,
                       time.perf_counter() + ASSIGN_SHARE * (deadline - time.perf_counter()))
    goals = np.full((len(session.ids), 2), -1, np.int64)
    ages = np.zeros(len(session.ids), np.float64)     # steps since each errand was given
    for i, eid in enumerate(session.errand):
        if eid is not None:
            e = session.errands[eid]
            goals[i] = e["cells"][e["next"]]
            ages[i] = t - e["assigned_step"]
    budget_ms = max(0.0, (deadline - time.perf_counter()) * 1000.0)
    with rt.lock:
        first, report = planner.step(cells, heads, goals, budget_ms, fixed, ages, seed=t)
        window = first[None] if report.status == TIMED_OUT else np.concatenate(
            [first[None], planner.committed], axis=0)
    names = ACTIONS[MODELS[session.model]]
    per_robot = window.T.tolist()
    answer = {"step": t, "robots": [{"id": rid, "actions": [names[a] for a in acts]}
                                    for rid, acts in zip(session.ids, per_robot)],
              "finished": finished, "assigned": assigned,
              "late": report.status == TIMED_OUT, "planning_ms": round(report.ms, 3)}
    if session.vda is not None:
        answer["orders"] = orders.step_orders(session, grid, planner, window, cells, heads,
                                              renew, t)
    session.cells = cells.tolist()
    session.heads = [int(h) for h in heads]
    session.step = t + 1
    return answer


def _assign(session: Session, planner: LifelongPlanner, vertex: np.ndarray, t: int,
            deadline: float) -> list[dict]:
    """Free robots take errands: those naming them first, then, of the pool's errands
    that may be matched now (:func:`planner_core.fleet.errands.open_errands`), the first
    :data:`MAX_CHOICE` by priority and age, at least total true distance."""
    free = {i for i, e in enumerate(session.errand) if e is None}
    out = []
    index = {rid: i for i, rid in enumerate(session.ids)}
    pool = []
    for eid, e in session.errands.items():
        if e["status"] != "waiting":
            continue
        i = index.get(e.get("robot")) if e.get("robot") is not None else None
        if i is not None:
            if i in free:
                free.discard(i)
                _give(session, i, eid, t, out)
            continue
        pool.append((-e.get("priority", 0.0), e["added"], eid))
    if not free or not pool:
        return out
    robots = sorted(free)[:MAX_MATCH]
    order = [eid for _, _, eid in sorted(pool)]
    starts = planner.vertices(np.array([session.errands[eid]["cells"][0] for eid in order],
                                       np.int64))
    busy = [session.errands[e]["cells"][session.errands[e]["next"]]
            for e in session.errand if e is not None]
    ok = open_errands(starts, planner.vertices(np.array(busy, np.int64).reshape(-1, 2)))
    pick = np.flatnonzero(ok)[:MAX_CHOICE]     # errands behind busy cells do not crowd out
    chosen = [order[k] for k in pick]
    waited = np.array([t - session.errands[eid]["added"] for eid in chosen], np.float64)
    pairs = assign_nearest(planner.tables, vertex[robots], starts[pick], waited=waited,
                           deadline=deadline)
    for r, k in pairs:
        _give(session, robots[r], chosen[k], t, out)
    return out


def _give(session: Session, i: int, eid: str, t: int, out: list[dict]) -> None:
    e = session.errands[eid]
    e["status"], e["robot"], e["assigned_step"] = "assigned", session.ids[i], t
    session.errand[i] = eid
    out.append({"errand": eid, "robot": session.ids[i]})
