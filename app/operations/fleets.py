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
import time
from dataclasses import dataclass

import orjson
from fastapi.responses import Response, StreamingResponse

from starlette.requests import Request

from planner_core.errors import InvalidRequest
from planner_core.fleet import session_orders as orders
from planner_core.fleet.session import FleetSession, out_of_turn
from planner_core.fleet.session_execution import SessionExecution
from planner_core.numbers import number_text

from ..errors import PayloadTooLarge, StoreUnavailable
from ..fleet_sessions import EVENTS_POLL_S, Fleets
from ..fleet_sessions.store import (ExecChanged, LeaseLost, Parts, StepConflict, UnknownFleet,
                                    in_flight, unknown_fleet)
from ..schemas import (ErrandList, ErrandsAnswer, ErrandsIn, FleetCreate, FleetInfo, FleetList,
                       FleetSummary, ProgressIn, StepIn)
from ..vda import header_blocks, metric_map
from .base import Context, Created

#: how long a change waits for the session's lease held by another (errands), seconds
LEASE_WAIT_S = 5.0
#: what a step's lease lasts beyond its budget, seconds (a replica killed mid-step holds
#: the session no longer than this)
LEASE_SLACK_S = 5.0
#: an event stream sends a comment when nothing happened this long, seconds (proxies
#: close silent connections)
EVENTS_KEEPALIVE_S = 15.0
#: a step's body: at most this many bytes, and as many again per robot (an observation),
#: or per VDA 5050 state message
STEP_BYTES = 64 * 1024
STEP_BYTES_PER_ROBOT = 1024
STEP_BYTES_PER_STATE = 16 * 1024
#: a progress call's budget, ms: its compare-and-set tries end past it
PROGRESS_MS = 1000.0
#: a progress call's body: at most this many bytes, and as many again per robot
PROGRESS_BYTES = 4 * 1024
PROGRESS_BYTES_PER_ROBOT = 128


@dataclass
class FleetRef:
    fleet_id: str


@dataclass
class EventsRef:
    fleet_id: str
    #: the stream ends after this many step events (None: when the session ends)
    limit: int | None = None
    #: the ``Last-Event-ID`` header: the stream resumes after this step
    last_event_id: str | None = None


@dataclass
class ErrandsRef:
    fleet_id: str
    body: ErrandsIn


@dataclass
class StepRef:
    fleet_id: str
    body: StepIn


@dataclass
class ProgressRef:
    fleet_id: str
    body: ProgressIn


def _info(s: FleetSession, ctx: Context, robots: bool = True) -> FleetInfo:
    body = {"fleet_id": s.id, "step": s.next_step, "map_id": s.map_ref, "map_version":
            s.map_version, "model": s.model, "window": s.window, "step_ms": s.step_ms,
            "assigner": s.assigner, "rollouts": s.rollouts, "follow": s.follow,
            "counts": s.counts(),
            "created_at": s.created_at, "idle_expiry_s": ctx.app.settings.fleet_idle_s,
            "state_bytes": s.stored_bytes or len(s.dumps()), "vda5050": s.vda}
    if robots:
        body["robots"] = s.robot_states()
    return FleetInfo(**body)


def _parts(s: FleetSession, answer: bytes | None = None) -> Parts:
    """What the store keeps of a session (:mod:`app.fleet_sessions.store`); with a
    step's ``answer``, the event that streams send of it."""
    parts = {"state": s.dumps(), "head": orjson.dumps(s.head())}
    if s.execution is not None:
        parts["exec"] = s.execution.dumps()
    if answer is not None:
        parts["event"] = _event(s, answer)
    return parts


def _event(s: FleetSession, answer: bytes) -> bytes:
    """The ``step`` event of the step just taken: its answer without the actions, the
    counts, and every robot's observed state."""
    event = orjson.loads(answer)
    event.pop("robots", None)
    event["counts"] = s.counts()
    event["robots"] = [{"id": r["id"], "x": r["cell"]["x"], "y": r["cell"]["y"],
                        "heading": r["heading"], "errand": r["errand"]}
                       for r in s.robot_states()]
    return b"id: %d\nevent: step\ndata: %s\n\n" % (s.next_step - 1, orjson.dumps(event))


def _headers(s: FleetSession, t: int, ctx: Context) -> None:
    """A VDA 5050 session's next block of headerIds per robot, from the robots' header
    counters (so that its messages follow the plans' and order updates' in one sequence
    per robot), when step ``t`` needs one."""
    if orders.headers_due(s, t):
        orders.take_headers(s, t, header_blocks(ctx.app.store, s.vda["manufacturer"], s.ids,
                                                ctx.caller, orders.HEADER_BLOCK))


def _owned(fid: str, owner: bytes | None, caller: str | None) -> None:
    """Another caller's session is not found."""
    if owner is not None and owner.decode() != (caller or ""):
        raise unknown_fleet(fid)


def _head(fleets: Fleets, fid: str, caller: str | None) -> dict:
    """The session's head (:meth:`FleetSession.head`), read without its state."""
    _, (owner, head) = fleets.sessions.get(fid, "owner", "head")
    _owned(fid, owner, caller)
    return orjson.loads(head)


def _read(ctx: Context, fid: str) -> tuple[int, FleetSession]:
    """The session ``fid`` of this caller (another's is not found) and its revision; a
    session found gone (expired) has its planners freed here."""
    rev, s, _ = _read_all(ctx, fid)
    return rev, s


def _read_all(ctx: Context, fid: str) -> tuple[int, FleetSession, int]:
    """:func:`_read`, with a following session's executor and its revision (else 0)."""
    fleets = ctx.app.fleets
    try:
        rev, (owner, state, execution, xrev) = fleets.sessions.get(fid, "owner", "state",
                                                                   "exec", "xrev")
    except UnknownFleet:
        fleets.planners.drop(fid)
        raise
    _owned(fid, owner, ctx.caller)
    return rev, FleetSession.loads(state, execution), int(xrev or 0)


def create_fleet(req: FleetCreate, ctx: Context) -> Created:
    """A session on a stored map, its robots checked (free cells, one per cell)."""
    vda = None
    if req.vda5050 is not None:
        metric_map(ctx.app.store.resolve(req.map_id)[0])
        vda = req.vda5050.model_dump(exclude_none=True)
    s = FleetSession.create(ctx.app.store, req.map_id, req.robots, model=req.model,
                            window=req.window, step_ms=req.step_ms, assigner=req.assigner,
                            rollouts=req.rollouts, vda=vda,
                            table_bytes=ctx.app.settings.fleet_table_bytes, owner=ctx.caller,
                            follow=req.follow)
    _headers(s, 0, ctx)
    parts = _parts(s)
    if s.follow:
        parts["xrev"] = b"0"
    ctx.app.fleets.sessions.create(s.id, parts, ctx.caller)
    return Created(_info(s, ctx), f"/v1/fleets/{s.id}")


def list_fleets(req: None, ctx: Context) -> FleetList:
    """The caller's sessions, from their heads (no state is decoded)."""
    now, out = time.time(), []
    for fid, raw in ctx.app.fleets.sessions.heads(ctx.caller).items():
        h = orjson.loads(raw)
        minutes = max(1 / 60, (now - h["created_at"]) / 60)
        out.append(FleetSummary(
            fleet_id=fid, map_id=h["map_id"], robots=h["robots"], step=h["next_step"],
            done=h["done"], errands_per_minute=round(h["done"] / minutes, 2),
            created_at=h["created_at"], last_change_s=round(max(0.0, now - h["touched_at"]), 3)))
    return FleetList(fleets=sorted(out, key=lambda f: f.created_at))


def get_fleet(req: FleetRef, ctx: Context) -> FleetInfo:
    return _info(_read(ctx, req.fleet_id)[1], ctx)


def delete_fleet(req: FleetRef, ctx: Context) -> None:
    _head(ctx.app.fleets, req.fleet_id, ctx.caller)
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
            store.write(s.id, _parts(s), rev)
    return ErrandsAnswer(accepted=accepted, refused=refused)


def list_errands(req: FleetRef, ctx: Context) -> ErrandList:
    return ErrandList(errands=_read(ctx, req.fleet_id)[1].errand_rows())


def step_body_bytes(head: dict) -> int:
    """The largest step body a session takes (its robots' observations, or VDA 5050
    states), in bytes."""
    per_robot = STEP_BYTES_PER_STATE if head["vda"] else STEP_BYTES_PER_ROBOT
    return STEP_BYTES + per_robot * head["robots"]


def check_step(request: Request, body: bytes) -> None:
    """Before a step's body is parsed: the session is the caller's, the body is no
    larger than its robots take (PAYLOAD_TOO_LARGE), and no other change of it is in
    flight (STEP_CONFLICT ``in_flight``). It reads the session's head, not its state."""
    fid, fleets = request.path_params["fleet_id"], request.app.state.svc.resources.fleets
    head = _head(fleets, fid, request.scope["state"].get("caller"))
    if len(body) > step_body_bytes(head):
        raise PayloadTooLarge("the step's body is larger than this session's robots "
                              "need", {"bytes": len(body), "max_bytes": step_body_bytes(head),
                                       "robots": head["robots"]})
    if fleets.sessions.leased(fid):
        raise in_flight(fid)


def check_progress(request: Request, body: bytes) -> None:
    """Before a progress call's body is parsed: the session is the caller's, and the body
    is no larger than its robots' counts take (PAYLOAD_TOO_LARGE)."""
    fid, fleets = request.path_params["fleet_id"], request.app.state.svc.resources.fleets
    head = _head(fleets, fid, request.scope["state"].get("caller"))
    most = PROGRESS_BYTES + PROGRESS_BYTES_PER_ROBOT * head["robots"]
    if len(body) > most:
        raise PayloadTooLarge("the progress call's body is larger than this session's "
                              "robots need", {"bytes": len(body), "max_bytes": most,
                                              "robots": head["robots"]})


def step_fleet(req: StepRef, ctx: Context) -> Response:
    """Step ``t`` of a session under its lease (:meth:`FleetSession.step` is the
    protocol), its new state written by compare-and-set. A step out of turn is refused
    from the session's head; a retry of the last step (the same observations) answers
    from the state read, without the lease."""
    body, fid, store = req.body, req.fleet_id, ctx.app.fleets.sessions
    head = _head(ctx.app.fleets, fid, ctx.caller)
    next_step, budget_ms = head["next_step"], body.budget_ms or head["step_ms"]
    if body.step != next_step:
        if body.step != next_step - 1:
            raise out_of_turn(body.step, next_step)
        again = _read(ctx, fid)[1].retry(body.step, body.robots, body.states)
        if again is not None:
            return Response(again, media_type="application/json")
    with store.lease(fid, budget_ms / 1000.0 + LEASE_SLACK_S, 0.0):
        rev, s, xrev = _read_all(ctx, fid)
        if body.step == s.next_step:
            _headers(s, body.step, ctx)
        answer = s.step(body.step, body.robots, ctx.time.deadline(budget_ms),
                        ctx.app.store, ctx.app.fleets.planners, states=body.states)
        while True:
            try:
                store.write(s.id, _parts(s, answer), rev, xrev if s.follow else None)
                break
            except LeaseLost:
                raise StepConflict("the session changed while this step planned (its "
                                   "lease ran out): nothing was applied; retry the step",
                                   {"step": body.step, "reason": "lease_lost"}) from None
            except ExecChanged:           # progress came while it planned: stage it anew
                _, (raw, x) = store.get(fid, "exec", "xrev")
                xrev, answer = int(x), s.stage(SessionExecution.loads(raw))
    return Response(answer, media_type="application/json")


def progress_fleet(req: ProgressRef, ctx: Context) -> Response:
    """A following session's progress call (:meth:`SessionExecution.progress`): it reads
    and writes the session's ``exec`` part alone, by compare-and-set, so it runs while a
    step plans; tried again while other calls change it, up to :data:`PROGRESS_MS`."""
    fid, fleets = req.fleet_id, ctx.app.fleets
    done = {r["id"]: r["done"] for r in req.body.robots}
    deadline = ctx.time.deadline(PROGRESS_MS)
    while True:
        _, (owner, raw, xrev) = fleets.sessions.get(fid, "owner", "exec", "xrev")
        _owned(fid, owner, ctx.caller)
        if raw is None:
            raise InvalidRequest("progress is for sessions made with follow",
                                 {"follow": False})
        x = SessionExecution.loads(raw)
        answer = x.progress_on(fid, done, ctx.app.store, fleets.planners)
        try:
            fleets.sessions.write_exec(fid, x.dumps(), int(xrev))
        except ExecChanged:
            if deadline.expired():
                raise StepConflict("other calls kept changing the session's progress",
                                   {"fleet_id": fid, "reason": "busy"}) from None
            continue
        return Response(orjson.dumps(answer), media_type="application/json")


def fleet_events(req: EventsRef, ctx: Context) -> StreamingResponse:
    """Server-Sent Events: one ``step`` event per step the session takes (written by the
    step: :func:`_event`), then an ``end`` event when the session ends. Steps taken faster
    than the stream polls (every 50 ms) are sent as the latest one. The streams of this
    replica share one read of the store per session per poll, and hold one of its
    ``max_event_streams`` slots each (a key its share)."""
    fid, fleets = req.fleet_id, ctx.app.fleets
    after = -1 if req.last_event_id is None else number_text(
        req.last_event_id, "Last-Event-ID", minimum=-1, integer=True)
    _head(fleets, fid, ctx.caller)

    async def stream():
        seen, sent, quiet = after, 0, 0.0
        try:
            yield b": fleet session " + fid.encode() + b"\n\n"
            while req.limit is None or sent < req.limit:
                try:
                    step, event = await asyncio.to_thread(fleets.events.latest, fid)
                except UnknownFleet:
                    yield b"event: end\ndata: {}\n\n"
                    return
                except StoreUnavailable:      # the shared store is away: wait for it
                    step, event = seen, None
                if event is not None and step > seen:
                    seen, sent, quiet = step, sent + 1, 0.0
                    yield event
                    continue
                await asyncio.sleep(EVENTS_POLL_S)
                quiet += EVENTS_POLL_S
                if quiet >= EVENTS_KEEPALIVE_S:
                    quiet = 0.0
                    yield b": keep-alive\n\n"
        finally:
            slot()

    events = stream()
    slot = fleets.streams.take(ctx.caller, events)
    return StreamingResponse(events, media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache"})
