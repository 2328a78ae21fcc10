"""Fleet sessions: POST /v1/fleets, GET and DELETE /v1/fleets/{id}, its errands and its
steps."""
from __future__ import annotations

from fastapi import APIRouter, Header, Query
from fastapi.responses import Response, StreamingResponse

from ..bodies import BodyRoute, check_first
from ..dependencies import KEYED, RunnerDep
from ..operations.fleets import (ErrandsRef, EventsRef, FleetRef, ProgressRef, StepRef,
                                 check_progress, check_step)
from ..schemas import (ErrandList, ErrandsAnswer, ErrandsIn, ErrorBody, FleetCreate, FleetInfo,
                       FleetList, ProgressAnswer, ProgressIn, StepAnswer, StepIn)

router = APIRouter(prefix="/v1/fleets", tags=["fleet sessions"], route_class=BodyRoute,
                   dependencies=KEYED)
ERRORS = {c: {"model": ErrorBody} for c in (401, 404, 408, 413, 415, 422, 503)}


@router.post("", status_code=201, response_model=FleetInfo, responses={
    **ERRORS, 201: {"description": "the session", "headers": {"Location": {
        "description": "the session: /v1/fleets/{fleet_id}", "schema": {"type": "string"}}}}},
             summary="Start a fleet session", operation_id="create_fleet")
async def create_fleet(req: FleetCreate, run: RunnerDep):
    """A live fleet on a stored map: its robots (a cell or a pose each, and a heading in
    the `rotation` model), stepped by `POST /v1/fleets/{id}/step`. Sessions live in the
    shared store with `PLANNER_STORE_URL=redis://...` (any replica serves any step), in
    this process otherwise; one ends after `PLANNER_FLEET_IDLE_S` without a change.
    Errors: OBSERVATION_CONFLICT (robots on blocked cells or on one cell, naming them),
    UNKNOWN_MAP (404), TOO_MANY_ROBOTS (413), OVERLOADED (503: `PLANNER_MAX_FLEETS`)."""
    return await run("create_fleet", req)


@router.get("", response_model=FleetList, responses=ERRORS,
            summary="This key's fleet sessions at a glance", operation_id="list_fleets")
async def list_fleets(run: RunnerDep):
    """Each running session of the caller's API key: its map, robots, next step, errands
    done (in all and a minute) and the seconds since its last change; read from the
    sessions' heads, never their whole state."""
    return await run("list_fleets", None)


@router.get("/{fleet_id}", response_model=FleetInfo, responses=ERRORS,
            summary="A fleet session's state", operation_id="get_fleet")
async def get_fleet(fleet_id: str, run: RunnerDep):
    """The next step, each robot's last observed state and errand, and the errand
    counts."""
    return await run("get_fleet", FleetRef(fleet_id))


@router.delete("/{fleet_id}", status_code=204, response_class=Response, responses=ERRORS,
               summary="End a fleet session", operation_id="delete_fleet")
async def delete_fleet(fleet_id: str, run: RunnerDep):
    return await run("delete_fleet", FleetRef(fleet_id))


@router.post("/{fleet_id}/errands", response_model=ErrandsAnswer, responses=ERRORS,
             summary="Add errands to a fleet session", operation_id="add_errands")
async def add_errands(fleet_id: str, req: ErrandsIn, run: RunnerDep):
    """Errands (an id, the cells to visit in order, an optional priority and robot) join
    the session's pool. One that cannot be reached (a cell blocked or outside the map,
    cells apart, or no robot that can get there) is refused with the reason; a
    duplicate id too."""
    return await run("add_errands", ErrandsRef(fleet_id, req))


@router.get("/{fleet_id}/errands", response_model=ErrandList, responses=ERRORS,
            summary="A fleet session's errands", operation_id="list_errands")
async def list_errands(fleet_id: str, run: RunnerDep):
    """Every errand with its status (waiting, assigned, done, failed), the index of its
    next cell, its robot, and for ended ones the step and (failed) the reason; the last
    ended errands are kept, as many as the session has robots (at least 100)."""
    return await run("list_errands", FleetRef(fleet_id))


@router.post("/{fleet_id}/step", response_model=StepAnswer, responses={
    **ERRORS, 409: {"model": ErrorBody}},
             summary="The next commands of every robot", operation_id="step_fleet")
@check_first(check_step)
async def step_fleet(fleet_id: str, req: StepIn, run: RunnerDep):
    """Step `t`: the robots' observed states in, each robot's actions out (`actions[0]`
    now, then its committed window), with the errands finished and assigned. A step is
    safe under delays: any robot may wait instead of doing its first action and the
    others still never collide. In a session made with `follow`, robots follow one
    another: the step plans from where each robot's staged actions end, and answers each
    robot's staged actions, `actions[0]` numbered `first`; a robot starts one only when
    `POST /v1/fleets/{id}/progress` says GO (observations may be left out; given, a robot
    off its staged actions is OBSERVATION_CONFLICT `off_plan`). A retry of the last step answers the same; another step
    number, or a change of the session in flight, is STEP_CONFLICT (409). Observations
    that cannot all be true (a robot on a blocked cell, two on one cell, a jump, a robot
    missing) are OBSERVATION_CONFLICT (422) naming the robots, and the session is left
    as it was. A map edit of the session's map is taken in at the next step; errands it
    cut off fail (`failed`)."""
    return await run("step_fleet", StepRef(fleet_id, req))


@router.post("/{fleet_id}/progress", response_model=ProgressAnswer, responses={
    **ERRORS, 409: {"model": ErrorBody}},
             summary="GO or STOP for every robot of a following session",
             operation_id="fleet_progress")
@check_first(check_progress)
async def fleet_progress(fleet_id: str, req: ProgressIn, run: RunnerDep):
    """A session made with `follow`, at the dispatcher's tick rate (10 Hz): each robot's
    actions finished since the session began in (`done`; robots left out finished
    nothing new, and a count below the known one changes nothing: a retry is harmless),
    and per robot GO or STOP out, with the action it would start (numbered `done`). A
    robot goes into a cell only once the robots the plan sends there before it have left.
    It plans nothing, runs while a step plans, and any replica answers it alike. A robot
    that reports more than it was given, or an unknown robot, is OBSERVATION_CONFLICT
    (422); a session without follow is INVALID_REQUEST; a body larger than 4 KiB + 128
    bytes per robot, PAYLOAD_TOO_LARGE (413), before it is parsed."""
    return await run("fleet_progress", ProgressRef(fleet_id, req))


@router.get("/{fleet_id}/events", response_class=StreamingResponse, responses={
    **ERRORS, 200: {"description": "the step events", "content": {"text/event-stream": {}}}},
            summary="A fleet session's steps as they happen (Server-Sent Events)",
            operation_id="fleet_events")
async def fleet_events(fleet_id: str, run: RunnerDep,
                       limit: int | None = Query(None, ge=1, le=1_000_000,
                                                 description="end after this many step "
                                                             "events"),
                       last_event_id: str | None = Header(
                           None, alias="Last-Event-ID", description="resume after this "
                           "step (the id of the last event received)")):
    """`text/event-stream`: an `event: step` per step the session takes — its `step`,
    `finished`, `assigned`, `failed`, `map_version`, `late`, `planning_ms`, the errand
    `counts`, and `robots` (each robot's observed cell, heading and errand at that step) —
    and `event: end` once the session ends. Each step event's `id` is its step. A stream
    starts with the latest step taken (a snapshot; none before the first step), or with
    the first step after `Last-Event-ID` (a client resuming). Steps that come faster than
    the stream polls (every 50 ms) arrive as the latest one; a comment every 15 s keeps
    proxies open."""
    return await run("fleet_events", EventsRef(fleet_id, limit, last_event_id))
