"""Fleet session operations: create, read, end a session; add and list errands; step.

A session's state lives in the session store (:mod:`app.fleet_sessions.store`: this
process, or Redis for every replica); each replica keeps the planner of a session it
served (:class:`app.fleet_sessions.stepping.Runtimes`). A step holds the session's lease
while it plans and writes its answer by compare-and-set, so a retry of step t returns
the answer that was written, and no step is applied twice.
"""
from __future__ import annotations

import asyncio
import time
import uuid
from dataclasses import dataclass

import numpy as np
import orjson
from fastapi.responses import Response, StreamingResponse

from planner_core.errors import InvalidRequest, PlanningError
from planner_core.frames import MAX_CELL, check_theta, to_cell
from planner_core.numbers import all_whole
from planner_core.grid import Grid

from ..fleet_sessions import orders
from ..fleet_sessions.state import Session
from ..fleet_sessions.stepping import (ObservationConflict, check_observations, check_tables,
                                       heading_of, reachable, step_session)
from ..fleet_sessions.store import LeaseLost, StepConflict, UnknownFleet, unknown_fleet
from ..schemas import ErrandList, ErrandsAnswer, ErrandsIn, FleetCreate, FleetInfo, StepIn
from ..schemas.fleets import SessionRobotIn
from ..vda import metric_map
from .base import Context, Created

#: how long a change waits for the session's lease held by another (errands), seconds
LEASE_WAIT_S = 5.0
#: what a step's lease lasts beyond its budget, seconds (a replica killed mid-step holds
#: the session no longer than this)
LEASE_SLACK_S = 5.0
#: how often an event stream looks for a new step, seconds, and sends a comment when
#: nothing happened (proxies close silent connections)
EVENTS_POLL_S = 0.05
EVENTS_KEEPALIVE_S = 15.0
#: seconds a step's budget keeps for the work around planning, at least and per robot and
#: errand kept: the request parsed before the handler and the answer and state written
#: after it (with these, 10,000 robots and 20,000 errands answered in 782-878 ms over HTTP
#: at a 1000 ms budget, one step in six late: docs/BENCHMARKS.md)
ANSWER_S = 0.005
ANSWER_S_PER_ROBOT = 35e-6
ANSWER_S_PER_ERRAND = 5e-6
#: and per robot of a session with VDA 5050 orders, whose answer is about ten times the
#: size (10,000 robots' orders took 250-280 ms to build and 5-8.5 MB)
ANSWER_S_PER_ORDER = 10e-6


@dataclass
class FleetRef:
    fleet_id: str


@dataclass
class EventsRef:
    fleet_id: str
    #: the stream ends after this many step events (None: when the session ends)
    limit: int | None = None


@dataclass
class ErrandsRef:
    fleet_id: str
    body: ErrandsIn


@dataclass
class StepRef:
    fleet_id: str
    body: StepIn


def _states(grid: Grid, robots) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Robots' cells ``(n, 2)`` and headings from their cells or poses (-1: a robot that
    gave neither a heading nor a pose's theta). Cells are read at once when every robot
    gives whole cell numbers; poses (and anything else) go through :func:`to_cell`."""
    n = len(robots)
    heads = np.array([-1 if r.heading is None else r.heading for r in robots], np.int64)
    if all(r.cell is not None for r in robots):
        xy = np.array([(r.cell["x"], r.cell["y"]) for r in robots], np.float64).reshape(n, 2)
        if all_whole(xy, MAX_CELL):
            return xy.astype(np.int64), heads, [r.id for r in robots]
    cells = np.empty((n, 2), np.int64)
    for k, r in enumerate(robots):
        point, frame = (r.cell, "cell") if r.cell is not None else (r.pose, "map")
        (x, y), _ = to_cell(grid, point["x"], point["y"], frame, f"robots[{r.id}]")
        cells[k] = (x, y)
        theta = None if r.pose is None else check_theta(r.pose.get("theta"),
                                                        f"robots[{r.id}].pose")
        if r.heading is None and theta is not None:
            heads[k] = heading_of(theta - grid.yaw)
    return cells, heads, [r.id for r in robots]


def _info(s: Session, ctx: Context, robots: bool = True) -> FleetInfo:
    body = {"fleet_id": s.id, "step": s.step, "map_id": s.map_ref, "map_version":
            s.map_version, "model": s.model, "window": s.window, "step_ms": s.step_ms,
            "assigner": s.assigner, "rollouts": s.rollouts, "counts": s.counts(),
            "created_at": s.created_at, "idle_expiry_s": ctx.settings.fleet_idle_s,
            "state_bytes": s.stored_bytes or len(s.dumps()), "vda5050": s.vda}
    if robots:
        body["robots"] = [{"id": rid, "cell": {"x": c[0], "y": c[1]}, "heading": h,
                           "errand": e}
                          for rid, c, h, e in zip(s.ids, s.cells, s.heads, s.errand)]
    return FleetInfo(**body)


def _owned(s: Session, ctx: Context) -> Session:
    if s.owner is not None and s.owner != ctx.caller:
        raise unknown_fleet(s.id)
    return s


def create_fleet(req: FleetCreate, ctx: Context) -> Created:
    """A session on a stored map, its robots checked (free cells, one per cell)."""
    grid, label = ctx.store.resolve(req.map_id)
    cells, heads, ids = _states(grid, req.robots)
    heads[heads < 0] = 0
    blocked = grid.impassable(False)
    check_tables(int(blocked.size - blocked.sum()), len(ids), ctx.settings.fleet_table_bytes)
    check_observations(blocked, ids, cells.tolist(), heads.tolist(), cells, heads, False)
    s = Session(id=uuid.uuid4().hex[:16], map_ref=req.map_id, map_version=label,
                model=req.model, window=req.window, step_ms=req.step_ms,
                assigner=req.assigner, rollouts=req.rollouts, ids=ids, cells=cells.tolist(),
                heads=[int(h) for h in heads], errand=[None] * len(ids), owner=ctx.caller)
    if req.vda5050 is not None:
        metric_map(grid)
        s.vda = req.vda5050.model_dump(exclude_none=True)
        orders.start(s)
    ctx.fleets.sessions.create(s)
    return Created(_info(s, ctx), f"/v1/fleets/{s.id}")


def get_fleet(req: FleetRef, ctx: Context) -> FleetInfo:
    _, s = ctx.fleets.sessions.get(req.fleet_id)
    return _info(_owned(s, ctx), ctx)


def delete_fleet(req: FleetRef, ctx: Context) -> None:
    _, s = ctx.fleets.sessions.get(req.fleet_id)
    _owned(s, ctx)
    ctx.fleets.sessions.delete(req.fleet_id)
    ctx.fleets.runtimes.drop(req.fleet_id)


def add_errands(req: ErrandsRef, ctx: Context) -> ErrandsAnswer:
    """Accept the errands whose cells a robot can reach; refuse the others, saying why."""
    store = ctx.fleets.sessions
    with store.lease(req.fleet_id, LEASE_WAIT_S + LEASE_SLACK_S, LEASE_WAIT_S):
        rev, s = store.get(req.fleet_id)
        _owned(s, ctx)
        grid, _ = ctx.store.resolve(s.map_version)
        rt = ctx.fleets.runtime(s, grid)
        robots = np.asarray(s.cells, np.int64).reshape(-1, 2)
        accepted, refused = [], []
        for e in req.body.errands:
            try:
                cells = [to_cell(grid, p["x"], p["y"], "cell", f"errands[{e.id}]")[0]
                         for p in e.cells]
                if e.id in s.errands:
                    raise InvalidRequest(f"errand {e.id!r} exists in this session",
                                         {"errand": e.id, "reason": "duplicate"})
                if e.robot is not None and e.robot not in s.ids:
                    raise InvalidRequest(f"errand {e.id!r} names robot {e.robot!r}, not "
                                         "in this session", {"errand": e.id,
                                                             "robot": e.robot})
                why = reachable(rt, cells, robots)
                if why is not None:
                    raise InvalidRequest(f"errand {e.id!r} cannot be reached: {why}",
                                         {"errand": e.id, "reason": "unreachable"})
            except InvalidRequest as err:
                refused.append({"id": e.id, "error": {"code": err.code,
                                                      "message": err.message,
                                                      "details": err.details}})
                continue
            s.errands[e.id] = {"cells": [list(c) for c in cells], "next": 0,
                               "status": "waiting", "priority": e.priority,
                               "robot": e.robot, "added": s.step}
            accepted.append(e.id)
        if accepted:
            s.touched_at = time.time()
            store.write(s, rev)
    return ErrandsAnswer(accepted=accepted, refused=refused)


def list_errands(req: FleetRef, ctx: Context) -> ErrandList:
    _, s = ctx.fleets.sessions.get(req.fleet_id)
    _owned(s, ctx)
    out = []
    for eid, e in s.errands.items():
        row = {"id": eid, "status": e["status"], "next": e["next"],
               "cells": [{"x": x, "y": y} for x, y in e["cells"]],
               "priority": e["priority"], "robot": e.get("robot")}
        for k in ("step", "reason"):
            if k in e:
                row[k] = e[k]
        out.append(row)
    return ErrandList(errands=out)


def step_fleet(req: StepRef, ctx: Context) -> Response:
    """Step ``t`` of a session: a retry of the last step answers what it answered; a
    step neither next nor last is STEP_CONFLICT; observations that cannot be true are
    OBSERVATION_CONFLICT, and the session is left as it was."""
    body = req.body
    store = ctx.fleets.sessions
    rev, s = store.get(req.fleet_id)
    _owned(s, ctx)
    if body.step == s.step - 1 and s.last is not None:
        return Response(s.last, media_type="application/json")
    budget_ms = body.budget_ms or s.step_ms
    with store.lease(req.fleet_id, budget_ms / 1000.0 + LEASE_SLACK_S, 0.0):
        if store.rev(req.fleet_id) != rev:   # changed since it was read: read it again
            rev, s = store.get(req.fleet_id)
        if body.step == s.step - 1 and s.last is not None:
            return Response(s.last, media_type="application/json")
        if body.step != s.step:
            raise StepConflict(f"step {body.step} is not this session's next step "
                               f"({s.step})", {"step": body.step, "expected": s.step,
                                               "reason": "stale" if body.step < s.step
                                               else "ahead"})
        answer = _step(s, body, ctx, budget_ms)
        try:
            store.write(s, rev)
        except LeaseLost:
            raise StepConflict("the session changed while this step planned (its lease "
                               "ran out): nothing was applied; retry the step",
                               {"step": body.step, "reason": "lease_lost"}) from None
    return Response(answer, media_type="application/json")


def _step(s: Session, body: StepIn, ctx: Context, budget_ms: float) -> bytes:
    began = time.perf_counter()
    grid, label = ctx.store.resolve(s.map_ref)
    index = {rid: i for i, rid in enumerate(s.ids)}
    robots = body.robots if body.states is None else _from_states(s, index, body.states)
    given = [r.id for r in robots]
    unknown = [rid for rid in given if rid not in index][:20]
    missing = sorted(set(s.ids) - set(given))[:20]
    if unknown or missing or len(given) != len(s.ids):
        raise ObservationConflict("a step reports every robot of the session once",
                                  {"unknown": unknown, "missing": missing,
                                   "reason": "robots"})
    order = np.array([index[rid] for rid in given], np.int64)
    cells, heads, _ = _states(grid, robots)
    at = np.empty_like(cells)
    at[order] = cells
    hd = np.empty_like(heads)
    hd[order] = heads
    unknown_heading = hd < 0                 # left out: the robot kept its heading
    hd[unknown_heading] = np.asarray(s.heads, np.int64)[unknown_heading]
    kept = _kept(s, ctx, grid, label, at)
    changed = label != s.map_version or kept != s.kept
    s.map_version, s.kept = label, kept
    rt = ctx.fleets.runtime(s, grid)
    check_observations(rt.planner.fg.blocked, s.ids, s.cells, s.heads, at, hd,
                       s.model == "rotation")
    failed = _fail_unreachable(s, rt, at) if changed else []
    per_robot = ANSWER_S_PER_ROBOT + (ANSWER_S_PER_ORDER if s.vda is not None else 0.0)
    deadline = began + budget_ms / 1000.0 - ANSWER_S - per_robot * len(s.ids) \
        - ANSWER_S_PER_ERRAND * len(s.errands)
    answer = step_session(s, rt, at, hd, deadline, grid)
    answer["failed"] = failed
    answer["map_version"] = label
    s.touched_at = time.time()
    s.last = orjson.dumps(answer)
    return s.last


def _kept(s: Session, ctx: Context, grid: Grid, label: str, at: np.ndarray) -> list[list[int]]:
    """The cells robots stand on that the map (version ``label``) blocks but that were
    free when they got there (free on the session's last version, or kept already):
    kept free until their robot leaves (the others never enter a cell a robot stands on).
    A robot on a cell blocked before is left to :func:`check_observations`."""
    blocked = grid.impassable(False)
    h, w = blocked.shape
    x, y = at[:, 0], at[:, 1]
    inside = (x >= 0) & (y >= 0) & (x < w) & (y < h)
    on = np.zeros(len(at), bool)
    on[inside] = blocked[y[inside], x[inside]]
    if not on.any():
        return []
    try:
        before = blocked if label == s.map_version else \
            ctx.store.resolve(s.map_version)[0].impassable(False)
    except PlanningError:                    # the last version is gone: keep none anew
        before = blocked
    was = {tuple(c) for c in s.kept}
    return sorted([int(x[i]), int(y[i])] for i in np.flatnonzero(on)
                  if (int(x[i]), int(y[i])) in was or (before.shape == blocked.shape and
                                                        not before[y[i], x[i]]))


def _from_states(s: Session, index: dict[str, int], states) -> list[SessionRobotIn]:
    """Robots' observed states from their VDA 5050 state messages
    (:func:`app.fleet_sessions.orders.observed`; ``index``: robot id -> its index);
    OBSERVATION_CONFLICT names those that give no position (not on their order's route,
    and no initialised ``agvPosition``)."""
    seen = [orders.observed(s, index.get(st["serialNumber"]), st) for st in states]
    lost = [o["id"] for o in seen if "cell" not in o and "pose" not in o][:20]
    if lost:
        raise ObservationConflict(
            f"robot(s) {', '.join(lost)} report neither a node of their order nor an "
            "initialised agvPosition", {"robots": lost, "reason": "no_position"})
    return [SessionRobotIn.model_construct(**o) for o in seen]     # their parts checked


def _fail_unreachable(s: Session, rt, at: np.ndarray) -> list[dict]:
    """After a map edit: the errands whose remaining cells no robot can reach fail."""
    out = []
    for eid, e in list(s.errands.items()):
        if e["status"] not in ("waiting", "assigned"):
            continue
        why = reachable(rt, [tuple(c) for c in e["cells"][e["next"]:]], at)
        if why is not None:
            robot = e.get("robot") if e["status"] == "assigned" else None
            s.end(eid, "failed", f"after a map edit: {why}")
            out.append({"errand": eid, "robot": robot, "step": s.step, "reason": why})
    return out


def fleet_events(req: EventsRef, ctx: Context) -> StreamingResponse:
    """Server-Sent Events: one ``step`` event per step the session takes (the step's
    answer without the actions, the counts, and every robot's observed state), then an
    ``end`` event when the session ends. Steps taken faster than the stream polls
    (every 50 ms) are sent as the latest one."""
    store = ctx.fleets.sessions
    _, s = store.get(req.fleet_id)
    _owned(s, ctx)
    fid = req.fleet_id

    def poll(seen: int) -> tuple[bytes | None, int]:
        """The event of a step after ``seen`` (None: none yet); raises UnknownFleet."""
        _, s = store.get(fid)
        if s.last is None or s.step - 1 <= seen:
            return None, seen
        answer = orjson.loads(s.last)
        answer.pop("robots", None)
        answer["counts"] = s.counts()
        answer["robots"] = [{"id": rid, "x": c[0], "y": c[1], "heading": h, "errand": e}
                            for rid, c, h, e in zip(s.ids, s.cells, s.heads, s.errand)]
        return b"event: step\ndata: " + orjson.dumps(answer) + b"\n\n", s.step - 1

    async def stream():
        seen, sent, quiet = -1, 0, 0.0
        yield b": fleet session " + fid.encode() + b"\n\n"
        while req.limit is None or sent < req.limit:
            try:
                event, seen = await asyncio.to_thread(poll, seen)
            except UnknownFleet:
                yield b"event: end\ndata: {}\n\n"
                return
            if event is not None:
                sent += 1
                quiet = 0.0
                yield event
                continue
            await asyncio.sleep(EVENTS_POLL_S)
            quiet += EVENTS_POLL_S
            if quiet >= EVENTS_KEEPALIVE_S:
                quiet = 0.0
                yield b": keep-alive\n\n"
    return StreamingResponse(stream(), media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache"})
