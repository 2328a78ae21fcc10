"""Fleet session operations: create, read, end a session; add and list errands; step.

A session is the library's :class:`planner_core.fleet.session.FleetSession`; its state
lives in the session store (:mod:`app.fleet_sessions.store`: this process, or Redis for
every replica), and each replica keeps the planner of a session it served
(:class:`planner_core.fleet.lifelong.SessionPlanners`). A step holds the
session's lease while it plans and writes its answer by compare-and-set, so a retry of
step t returns the answer that was written, and no step is applied twice.
"""
from __future__ import annotations

import asyncio
from dataclasses import dataclass

import orjson
from fastapi.responses import Response, StreamingResponse

from planner_core.fleet.session import FleetSession

from ..fleet_sessions.store import LeaseLost, StepConflict, UnknownFleet, unknown_fleet
from ..schemas import ErrandList, ErrandsAnswer, ErrandsIn, FleetCreate, FleetInfo, StepIn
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


def _info(s: FleetSession, ctx: Context, robots: bool = True) -> FleetInfo:
    body = {"fleet_id": s.id, "step": s.next_step, "map_id": s.map_ref, "map_version":
            s.map_version, "model": s.model, "window": s.window, "step_ms": s.step_ms,
            "assigner": s.assigner, "rollouts": s.rollouts, "counts": s.counts(),
            "created_at": s.created_at, "idle_expiry_s": ctx.app.settings.fleet_idle_s,
            "state_bytes": s.stored_bytes or len(s.dumps()), "vda5050": s.vda}
    if robots:
        body["robots"] = s.robot_states()
    return FleetInfo(**body)


def _read(ctx: Context, fid: str) -> tuple[int, FleetSession]:
    """The session ``fid`` of this caller (another's is not found) and its revision; a
    session found gone (expired) has its planners freed here."""
    fleets = ctx.app.fleets
    try:
        rev, state = fleets.sessions.get(fid)
    except UnknownFleet:
        fleets.planners.drop(fid)
        raise
    s = FleetSession.loads(state)
    if s.owner is not None and s.owner != ctx.caller:
        raise unknown_fleet(s.id)
    return rev, s


def create_fleet(req: FleetCreate, ctx: Context) -> Created:
    """A session on a stored map, its robots checked (free cells, one per cell)."""
    vda = None
    if req.vda5050 is not None:
        metric_map(ctx.app.store.resolve(req.map_id)[0])
        vda = req.vda5050.model_dump(exclude_none=True)
    s = FleetSession.create(ctx.app.store, req.map_id, req.robots, model=req.model,
                            window=req.window, step_ms=req.step_ms, assigner=req.assigner,
                            rollouts=req.rollouts, vda=vda,
                            table_bytes=ctx.app.settings.fleet_table_bytes, owner=ctx.caller)
    ctx.app.fleets.sessions.create(s.id, s.dumps())
    return Created(_info(s, ctx), f"/v1/fleets/{s.id}")


def get_fleet(req: FleetRef, ctx: Context) -> FleetInfo:
    return _info(_read(ctx, req.fleet_id)[1], ctx)


def delete_fleet(req: FleetRef, ctx: Context) -> None:
    _read(ctx, req.fleet_id)
    ctx.app.fleets.sessions.delete(req.fleet_id)
    ctx.app.fleets.planners.drop(req.fleet_id)


def add_errands(req: ErrandsRef, ctx: Context) -> ErrandsAnswer:
    """Accept the errands whose cells a robot can reach; refuse the others, saying why."""
    store = ctx.app.fleets.sessions
    with store.lease(req.fleet_id, LEASE_WAIT_S + LEASE_SLACK_S, LEASE_WAIT_S):
        rev, s = _read(ctx, req.fleet_id)
        accepted, refused = s.add_errands(req.body.errands, ctx.app.store,
                                          ctx.app.fleets.planners,
                                          ctx.app.settings.max_session_errands)
        if accepted:
            store.write(s.id, s.dumps(), rev)
    return ErrandsAnswer(accepted=accepted, refused=refused)


def list_errands(req: FleetRef, ctx: Context) -> ErrandList:
    return ErrandList(errands=_read(ctx, req.fleet_id)[1].errand_rows())


def step_fleet(req: StepRef, ctx: Context) -> Response:
    """Step ``t`` of a session under its lease (:meth:`FleetSession.step` is the
    protocol), its new state written by compare-and-set; a retry of the last step (the
    same observations) answers from the state read, without the lease."""
    body, store = req.body, ctx.app.fleets.sessions
    rev, s = _read(ctx, req.fleet_id)
    again = s.retry(body.step, body.robots, body.states)
    if again is not None:
        return Response(again, media_type="application/json")
    budget_ms = body.budget_ms or s.step_ms
    with store.lease(req.fleet_id, budget_ms / 1000.0 + LEASE_SLACK_S, 0.0):
        if store.rev(req.fleet_id) != rev:   # changed since it was read: read it again
            rev, s = _read(ctx, req.fleet_id)
        answer = s.step(body.step, body.robots, ctx.time.deadline(budget_ms), ctx.app.store,
                        ctx.app.fleets.planners, states=body.states)
        try:
            store.write(s.id, s.dumps(), rev)
        except LeaseLost:
            raise StepConflict("the session changed while this step planned (its lease "
                               "ran out): nothing was applied; retry the step",
                               {"step": body.step, "reason": "lease_lost"}) from None
    return Response(answer, media_type="application/json")


def fleet_events(req: EventsRef, ctx: Context) -> StreamingResponse:
    """Server-Sent Events: one ``step`` event per step the session takes (the step's
    answer without the actions, the counts, and every robot's observed state), then an
    ``end`` event when the session ends. Steps taken faster than the stream polls
    (every 50 ms) are sent as the latest one."""
    store = ctx.app.fleets.sessions
    _read(ctx, req.fleet_id)
    fid = req.fleet_id

    def poll(seen: int) -> tuple[bytes | None, int]:
        """The event of a step after ``seen`` (None: none yet); raises UnknownFleet."""
        s = FleetSession.loads(store.get(fid)[1])
        if s.last is None or s.next_step - 1 <= seen:
            return None, seen
        answer = orjson.loads(s.last)
        answer.pop("robots", None)
        answer["counts"] = s.counts()
        answer["robots"] = [{"id": r["id"], "x": r["cell"]["x"], "y": r["cell"]["y"],
                             "heading": r["heading"], "errand": r["errand"]}
                            for r in s.robot_states()]
        return b"event: step\ndata: " + orjson.dumps(answer) + b"\n\n", s.next_step - 1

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
