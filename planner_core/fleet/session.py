"""A fleet session: a live fleet that a dispatcher steps all day, as one library object.

A :class:`FleetSession` owns its robots (ids, last observed cells and headings, the errand
each does), its errands (:class:`~.errands.Errand`), its step counter, the map version it
plans on and, with ``vda``, its VDA 5050 orders (:mod:`.session_orders`). Its state is plain
data (:meth:`FleetSession.dumps`: one compressed JSON document), so a store can hold it and
any process take the next step; what it plans with is kept per process
(:class:`~.lifelong.SessionPlanners`).

A step (:meth:`FleetSession.step`) is the session's next, or a retry of the last with the
same observations, which answers what it answered; any other is STEP_CONFLICT. Observed
states that cannot all be true are OBSERVATION_CONFLICT, the session unchanged. Errands
progress and end, free robots take errands (:func:`.errands.take_errands`), and the
lifelong planner gives each robot its actions. Every step plans afresh, its random draws
from the step's number: any process plans a step as another would (exactly so with a
fixed number of rollouts).

Two ways to stay safe when robots run late:

- ``follow`` False (lockstep): a step answers ``actions[0]`` now, then the committed
  window, and robots never follow one another, so whichever fail to do their first
  action, the others never share a cell or swap with them.
- ``follow`` True (by dependencies, :mod:`.session_execution`): robots may follow one
  another. A step plans from where each robot's staged actions end and stages its window
  in the session's executor; the answer gives each robot its staged actions, with the number
  of ``actions[0]`` (``first``: the actions it had finished when they were staged) and what
  each of its moves waits for (``after``). The dispatcher reports
  progress (:meth:`FleetSession.progress`: actions finished since the session began) at
  its tick rate and starts a robot's next action only on GO. Errands progress by the cells
  the robots' finished actions took them through.
"""
from __future__ import annotations

import hashlib
import math
import time
import uuid
import zlib
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Sequence

import numpy as np
import orjson

from ..budget import Deadline
from ..errors import InvalidRequest, ObservationConflict, PlanningError, StepConflict
from ..frames import MAX_CELL, check_theta, to_cell
from ..grid import Grid, MapSource
from ..numbers import all_whole
from . import session_orders as orders
from .errands import ASSIGN_SHARE, Errand, ErrandStatus, errand_of, take_errands
from .lifelong import TIMED_OUT, SessionPlanner, SessionPlanners, check_tables
from .models import ACTIONS, MODELS
from .session_execution import SessionExecution, walk

#: ended (done or failed) errands a session keeps for its listing: as many as its robots,
#: and at least this many
KEEP_ENDED = 100
#: seconds a step keeps for its answer and state after planning, at least and per robot
#: and errand (and per robot's VDA 5050 order); docs/BENCHMARKS.md measures them
ANSWER_S = 0.005
ANSWER_S_PER_ROBOT = 35e-6
ANSWER_S_PER_ERRAND = 5e-6
ANSWER_S_PER_ORDER = 10e-6


class Planned(NamedTuple):
    """What a following session's step planned, until it is staged
    (:meth:`FleetSession.stage`): its number, the window ``(k, n)``, the answer's other
    fields, the executor's finished counts, cells, headings and staged actions as it
    was read, the digest of the observations, the graph and map planned on, and the
    VDA 5050 bases before the step (None: no orders)."""
    t: int
    window: np.ndarray
    answer: dict
    done: np.ndarray
    pos: np.ndarray
    head: np.ndarray
    staged: list[list[int]]
    seen: str
    fg: Any
    grid: Grid
    base: list[list[int]] | None


@dataclass
class Observation:
    """A robot's observed state: a ``cell`` (``{"x", "y"}``) or a ``pose`` (metres and
    radians in the map frame, ``{"x", "y", "theta"}``), and a heading (None: from the
    pose's theta, else kept)."""
    id: str
    cell: dict | None = None
    pose: dict | None = None
    heading: int | None = None


@dataclass
class FleetSession:
    """One fleet session's state. ``map_ref`` is the map as the session was created on (a
    name follows its edits); ``map_version`` the version it plans on now. ``next_step``
    is the next step to plan; ``last`` the answer of the step before it (JSON bytes), for
    a retry."""
    id: str
    map_ref: str
    map_version: str
    model: str
    window: int
    step_ms: float
    assigner: str
    ids: list[str]
    cells: list[list[int]]
    heads: list[int]
    #: per robot, the id of its errand (None: free)
    errand: list[str | None]
    errands: dict[str, Errand] = field(default_factory=dict)
    next_step: int = 0
    finished: int = 0
    failed: int = 0
    created_at: float = field(default_factory=time.time)
    touched_at: float = field(default_factory=time.time)
    owner: str | None = None
    last: bytes | None = None
    #: ids of ended errands, oldest first (bounded: see KEEP_ENDED)
    ended: list[str] = field(default_factory=list)
    #: cells a map edit blocked while a robot stood there, kept free until it leaves
    kept: list[list[int]] = field(default_factory=list)
    #: VDA 5050 order header fields (None: no orders)
    vda: dict[str, Any] | None = None
    #: per robot, its order's last base node (:mod:`.session_orders`)
    base: list[list[int]] | None = None
    #: the robots' blocks of VDA 5050 headerIds (:func:`.session_orders.take_headers`)
    headers: dict[str, Any] | None = None
    #: PIBT rollouts per step (0: as many as half the budget allows; n: exactly n)
    rollouts: int = 0
    #: a digest of what the last step was told (its observations), to tell a retry from a
    #: different step under the same number
    last_seen: str | None = None
    #: robots follow one another, safe by execution (:mod:`.session_execution`)
    follow: bool = False
    #: following: per robot, its finished actions, its flat cell and heading, and its
    #: actions from there (done and staged) as the last step saw them: the next step
    #: follows errands along the actions finished since
    ran: list[list[int]] | None = None
    ran_actions: list[list[int]] | None = None
    #: following: per robot, the errand whose last cell its staged actions reach (done
    #: when it gets there; the robot takes its next errand from there meanwhile)
    closing: list[str | None] | None = None
    #: following with VDA 5050: per robot, its finished actions at its order's node 0
    done0: list[int] | None = None
    #: bytes of the stored document this state was read from (0: not read)
    stored_bytes: int = field(default=0, compare=False)
    #: following: the executor's state (stored apart: :meth:`dumps` leaves it out)
    execution: SessionExecution | None = field(default=None, compare=False, repr=False)
    #: following: the window the last step planned and its answer, until it is staged
    _pending: "Planned | None" = field(default=None, compare=False, repr=False)

    @classmethod
    def create(cls, maps: MapSource, map_ref: str, robots: Sequence[Observation], *,
               model: str = "rotation", window: int = 3, step_ms: float = 1000.0,
               assigner: str = "nearest", rollouts: int = 0,
               vda: dict[str, Any] | None = None, table_bytes: int | None = None,
               owner: str | None = None, follow: bool = False) -> "FleetSession":
        """A session on map ``map_ref`` with ``robots`` (free cells, one per cell; a
        heading left out is east); ``table_bytes`` bounds its distance tables;
        ``follow``: robots follow one another, safe by execution."""
        grid, label = maps.resolve(map_ref)
        cells, heads = observed_states(grid, robots)
        heads[heads < 0] = 0
        ids = [r.id for r in robots]
        if len(set(ids)) != len(ids):
            raise InvalidRequest("robot ids must be unique", {"robots": len(ids)})
        blocked = grid.impassable(False)
        if table_bytes is not None:
            check_tables(int(blocked.size - blocked.sum()), len(ids), table_bytes)
        check_observations(blocked, ids, cells.tolist(), heads.tolist(), cells, heads, False)
        s = cls(id=uuid.uuid4().hex[:16], map_ref=map_ref, map_version=label, model=model,
                window=window, step_ms=step_ms, assigner=assigner, rollouts=rollouts,
                ids=ids, cells=cells.tolist(), heads=[int(h) for h in heads],
                errand=[None] * len(ids), owner=owner, vda=vda, follow=follow)
        if vda is not None:
            orders.start(s)
        if follow:
            s.execution = SessionExecution.start(ids, MODELS[model], window, grid.width,
                                                 label, s.cells, s.heads)
            s.ran = [[0, y * grid.width + x, h] for (x, y), h in zip(s.cells, s.heads)]
            s.ran_actions = [[] for _ in ids]
            s.closing = [None] * len(ids)
        return s

    # -- storage ------------------------------------------------------------------------
    def dumps(self) -> bytes:
        d = {k: v for k, v in self.__dict__.items()
             if k not in ("last", "stored_bytes", "errands", "execution", "_pending")}
        d["errands"] = {k: e.__dict__ for k, e in self.errands.items()}
        d["last"] = None if self.last is None else self.last.decode()
        return zlib.compress(orjson.dumps(d), 1)

    @classmethod
    def loads(cls, raw: bytes, execution: bytes | None = None) -> "FleetSession":
        """The session :meth:`dumps` wrote, with a following session's ``execution``
        (:meth:`.session_execution.SessionExecution.dumps`)."""
        d = orjson.loads(zlib.decompress(raw))
        last = d.pop("last")
        errands = {k: Errand(**e) for k, e in d.pop("errands").items()}
        return cls(**d, errands=errands, last=None if last is None else last.encode(),
                   stored_bytes=len(raw), execution=None if execution is None else
                   SessionExecution.loads(execution))

    def head(self) -> dict[str, Any]:
        """What a step is checked against before its body is read whole or this state
        decoded (the next step, the robots, the step budget in ms, whether it takes VDA
        5050 states), and what a list of sessions shows (its map, errands done, when it
        was made and last changed, Unix seconds)."""
        return {"next_step": self.next_step, "robots": len(self.ids),
                "step_ms": self.step_ms, "vda": self.vda is not None,
                "map_id": self.map_ref, "done": self.finished,
                "created_at": self.created_at, "touched_at": self.touched_at}

    # -- reading ------------------------------------------------------------------------
    def counts(self) -> dict[str, int]:
        waiting = sum(1 for e in self.errands.values() if e.status == "waiting")
        assigned = sum(1 for e in self.errands.values() if e.status == "assigned")
        return {"robots": len(self.ids), "waiting": waiting, "assigned": assigned,
                "done": self.finished, "failed": self.failed}

    def robot_states(self) -> list[dict]:
        """Each robot's last observed cell, heading and errand."""
        return [{"id": rid, "cell": {"x": c[0], "y": c[1]}, "heading": h, "errand": e}
                for rid, c, h, e in zip(self.ids, self.cells, self.heads, self.errand)]

    def errand_rows(self) -> list[dict]:
        """Every errand kept, as the protocol lists them."""
        return [e.row(eid) for eid, e in self.errands.items()]

    def planner(self, grid: Grid, planners: SessionPlanners) -> SessionPlanner:
        """This session's planner on its map version ``grid`` (made on first use)."""
        return planners.get(self.id, self.map_version, grid, self.model, self.window,
                            len(self.ids), tuple(map(tuple, self.kept)), self.rollouts)

    # -- changes ------------------------------------------------------------------------
    def add_errands(self, errands: Sequence[Any], maps: MapSource,
                    planners: SessionPlanners,
                    max_open: int | None = None) -> tuple[list[str], list[dict]]:
        """Accept the errands (objects with ``id``, ``cells`` as ``{"x", "y"}``,
        ``priority``, ``robot``) whose cells a robot can reach, while the session holds
        fewer than ``max_open`` open (waiting or assigned); refuse the others, saying why.
        Returns the accepted ids and the refused ``{"id", "error"}``."""
        grid, _ = maps.resolve(self.map_version)
        sp = self.planner(grid, planners)
        robots = np.asarray(self.cells, np.int64).reshape(-1, 2)
        accepted, refused = [], []
        room = math.inf if max_open is None else \
            max_open - sum(e.status in ("waiting", "assigned") for e in self.errands.values())
        for e in errands:
            try:
                self.errands[e.id] = errand_of(
                    e, grid, self, lambda cells: sp.unreachable(cells, robots),
                    max_open if len(accepted) >= room else None)
            except InvalidRequest as err:
                refused.append({"id": e.id, "error": {
                    "code": err.code, "message": err.message, "details": err.details}})
                continue
            accepted.append(e.id)
        if accepted:
            self.touched_at = time.time()
        return accepted, refused

    def end(self, eid: str, status: ErrandStatus, reason: str | None = None) -> None:
        """Errand ``eid`` ends (done or failed) at this step; its robot is freed."""
        e = self.errands[eid]
        if e.status == "assigned" and eid in self.errand:
            self.errand[self.errand.index(eid)] = None
        if self.closing is not None and eid in self.closing:
            self.closing[self.closing.index(eid)] = None
        e.status, e.step, e.reason = status, self.next_step, reason or e.reason
        if status == "done":
            self.finished += 1
        else:
            self.failed += 1
        self.ended.append(eid)
        keep = max(KEEP_ENDED, len(self.ids))
        if len(self.ended) > keep:
            for old in self.ended[:len(self.ended) - keep]:
                self.errands.pop(old, None)
            del self.ended[:len(self.ended) - keep]

    def retry(self, t: int, robots: Sequence[Observation] | None = None,
              states: Sequence[dict] | None = None) -> bytes | None:
        """The answer of step ``t`` when it is the retry of the last step, else None;
        STEP_CONFLICT (``reason`` changed) when step ``t`` was told other observations."""
        if t != self.next_step - 1 or self.last is None:
            return None
        if _seen(robots, states) != self.last_seen:
            raise StepConflict(f"step {t} was planned from other observations: a retry "
                               "sends what the step sent; the next step is "
                               f"{self.next_step}", {"step": t, "expected": self.next_step,
                                                     "reason": "changed"})
        return self.last

    def step(self, t: int, robots: Sequence[Observation] | None, deadline: Deadline,
             maps: MapSource, planners: SessionPlanners,
             states: Sequence[dict] | None = None) -> bytes:
        """Step ``t`` from every robot's observed state (``robots``, or VDA 5050 ``states``
        messages), planned before ``deadline`` (none: the session's ``step_ms``); returns
        the answer as JSON bytes (a retry: what step ``t`` answered). Raises STEP_CONFLICT
        or OBSERVATION_CONFLICT with the session unchanged."""
        if math.isinf(deadline.at):
            deadline = Deadline.after_ms(self.step_ms)
        again = self.retry(t, robots, states)
        if again is not None:
            return again
        if t != self.next_step:
            raise out_of_turn(t, self.next_step)
        if self.follow:
            return self._step_following(t, robots, deadline, maps, planners, states)
        grid, label = maps.resolve(self.map_ref)
        index = {rid: i for i, rid in enumerate(self.ids)}
        if robots is None and states is None:
            raise InvalidRequest("a step of a session without follow reports every "
                                 "robot's state (robots or states)", {"follow": False})
        if states is not None:
            robots = [Observation(**o) for o in orders.observations(self, index, states)]
        at, hd = self._observed(grid, index, robots)
        kept = self._kept(maps, grid, label, at)
        changed = label != self.map_version or kept != self.kept
        self.map_version, self.kept = label, kept
        sp = self.planner(grid, planners)
        check_observations(sp.planner.fg.blocked, self.ids, self.cells, self.heads, at, hd,
                           self.model == "rotation")
        failed = self._fail_unreachable(sp, at) if changed else []
        per_robot = ANSWER_S_PER_ROBOT + (ANSWER_S_PER_ORDER if self.vda else 0.0)
        answer = self._advance(sp, at, hd, deadline.less(
            ANSWER_S + per_robot * len(self.ids) + ANSWER_S_PER_ERRAND * len(self.errands)),
            grid)
        answer["failed"] = failed
        answer["map_version"] = label
        self.touched_at = time.time()
        self.last, self.last_seen = orjson.dumps(answer), _seen(robots, states)
        return self.last

    # -- following: progress, and steps that stage their window -------------------------
    def progress(self, done: dict[str, int], maps: MapSource,
                 planners: SessionPlanners) -> dict:
        """A following session's progress call (:meth:`.session_execution.SessionExecution.progress`):
        each robot's actions finished since the session began in, GO or STOP out."""
        return self._following().progress_on(self.id, done, maps, planners)

    def _following(self) -> SessionExecution:
        if not self.follow or self.execution is None:
            raise InvalidRequest("progress is for sessions made with follow",
                                 {"follow": self.follow})
        return self.execution

    def _step_following(self, t: int, robots: Sequence[Observation] | None,
                        deadline: Deadline, maps: MapSource, planners: SessionPlanners,
                        states: Sequence[dict] | None = None) -> bytes:
        """Step ``t`` of a following session: errands along the actions finished since the
        last step, free robots take errands, and the planner plans from where the staged
        actions end; the window is staged on :attr:`execution` (:meth:`stage`). VDA 5050
        ``states`` report each robot's progress (the nodes of its order it passed)."""
        x = self._following()
        grid, label = maps.resolve(self.map_ref)
        seen = _seen(robots, states)
        if states is not None:
            self._every_robot(x.index(), [st["serialNumber"] for st in states])
            x.progress_on(self.id, orders.following_done(self, states), maps, planners)
        if robots is not None:
            at, hd = self._observed(grid, x.index(), robots)
            bad = [self.ids[i] for i in x.off_plan(at, hd)[:20]]
            if bad:
                raise ObservationConflict(
                    f"robot(s) {', '.join(bad)} observed off their staged actions (neither "
                    "where their finished actions left them nor where the next one ends)",
                    {"robots": bad, "reason": "off_plan"})
        ahead = np.ones(len(self.ids), np.int64) if self.vda is None else \
            np.maximum(orders.released_ahead(self, x.arrays["done"]), 1)
        kept = self._kept(maps, grid, label, x.cells_ahead(ahead))
        changed = label != self.map_version or kept != self.kept
        if changed:
            x.cut(grid, kept, ahead)
            # what the cut kept (a move that may be under way) stays free, whatever the
            # versions before said
            kept = sorted(set(map(tuple, kept)) | set(map(tuple, x.blocked_cells(
                grid.impassable(False)))))
            kept = [list(c) for c in kept]
            self._reopen(x)
        self.map_version, self.kept = label, kept
        x.map_version, x.kept = label, kept
        sp = self.planner(grid, planners)
        pred, pred_h = x.predicted
        failed = self._fail_unreachable(sp, pred) if changed else []
        budget = deadline.less(ANSWER_S + ANSWER_S_PER_ROBOT * len(self.ids)
                               + ANSWER_S_PER_ERRAND * len(self.errands))
        finished = self._errands_along(x, t)
        ahead = self._ahead(x)
        planner = sp.planner
        assigned: list[dict] = []
        for i, eid in take_errands(self.errand, self.errands, self.ids, planner,
                                   planner.vertices(pred), t, budget.share(ASSIGN_SHARE)):
            self._give(i, eid, t, assigned)
        goals = np.full((len(self.ids), 2), -1, np.int64)
        ages = np.zeros(len(self.ids), np.float64)
        for i, eid in enumerate(self.errand):
            if eid is not None:
                e = self.errands[eid]
                goals[i] = e.cells[ahead[i] if e.assigned_step < t else e.next]
                ages[i] = t - e.assigned_step
        with sp.lock:
            first, report = planner.step(pred, pred_h, goals,
                                         max(0.0, budget.remaining_ms()), None, ages, seed=t)
            window = first[None] if report.status == TIMED_OUT else np.concatenate(
                [first[None], planner.committed], axis=0)
        answer = {"step": t, "finished": finished, "assigned": assigned,
                  "late": report.status == TIMED_OUT, "planning_ms": round(report.ms, 3),
                  "failed": failed, "map_version": label}
        self._pending = Planned(t, window, answer, x.arrays["done"].copy(),
                                x.arrays["pos"].copy(), x.arrays["head"].copy(),
                                x.staged_lists(), seen, planner.fg, grid,
                                None if self.base is None else [list(b) for b in self.base])
        self.next_step = t + 1
        self.touched_at = time.time()
        return self.stage(x)

    def stage(self, x: SessionExecution) -> bytes:
        """Stage the window the last step planned on executor state ``x`` (the newest: a
        store's progress calls may have changed it while the step planned), and answer
        the step: each robot's staged actions, ``actions[0]`` numbered ``first``."""
        t, window, answer, done0, pos0, head0, staged0, seen, fg, grid, base = self._pending
        ex = x.executor(fg)
        ex.adopt(window)
        x.keep(ex, fg)
        x.step = t
        names = ACTIONS[MODELS[self.model]]
        ran, ran_actions, robots = [], [], []
        done = ex.done.tolist()
        waits = ex.dependencies()
        for i, (rid, deps) in enumerate(zip(self.ids, waits)):
            acts = ex.actions(i).tolist()
            d = int(done[i] - done0[i])
            ran.append([int(done0[i]), int(pos0[i]), int(head0[i])])
            ran_actions.append(staged0[i][:d] + acts)
            robots.append({"id": rid, "actions": [names[a] for a in acts], "first": done[i],
                           "after": [{"action": done[i] + k, "robot": self.ids[p],
                                      "done": None if n is None else done[p] + n + 1}
                                     for k, p, n in deps]})
        self.ran, self.ran_actions = ran, ran_actions
        if self.vda is not None:
            self.base = [list(b) for b in base]
            answer = {**answer, "orders": orders.following_orders(self, grid, fg, ex, waits, t)}
        self.execution = x
        now, now_h = x.now
        self.cells, self.heads = now.tolist(), [int(h) for h in now_h]
        out = {"step": t, "robots": robots, **{k: v for k, v in answer.items()
                                               if k != "step"}}
        self.last, self.last_seen = orjson.dumps(out), seen
        return self.last

    def _errands_along(self, x: SessionExecution, t: int) -> list[dict]:
        """Errands progress by the cells each robot's finished actions took it through
        since the last step (its cell then first; a robot that stands still, its cell),
        one cell of its errand at a time; the finished ones."""
        done = x.arrays["done"].tolist()
        finished = []
        model = MODELS[self.model]
        for i in range(len(self.ids)):
            if self.errand[i] is None and self.closing[i] is None:
                continue
            d0, cell, head = self.ran[i]
            path = walk(model, x.width, cell, head, self.ran_actions[i][:done[i] - d0])
            for eid in (self.closing[i], self.errand[i]):
                if eid is None:
                    continue
                e = self.errands[eid]
                while path and e.status == "assigned":
                    c = path.pop(0)
                    if c == e.goal[1] * x.width + e.goal[0]:
                        e.next += 1
                        if e.next == len(e.cells):
                            self.end(eid, "done")
                            finished.append({"errand": eid, "robot": self.ids[i],
                                             "step": t})
                if e.status == "assigned":
                    break                    # the closing errand is not done yet
        return finished

    def _reopen(self, x: SessionExecution) -> None:
        """After a map edit cut the staged actions: an errand whose last cell its robot's
        staged actions no longer reach goes back to its robot, or to the pool when the
        robot has the next one already."""
        model, staged = MODELS[self.model], x.staged_lists()
        pos, head = x.arrays["pos"].tolist(), x.arrays["head"].tolist()
        for i, eid in enumerate(self.closing):
            if eid is None:
                continue
            gx, gy = self.errands[eid].goal
            if gy * x.width + gx in walk(model, x.width, pos[i], head[i], staged[i]):
                continue
            self.closing[i] = None
            if self.errand[i] is None:
                self.errand[i] = eid
            else:
                self.errands[eid].status = "waiting"

    def _ahead(self, x: SessionExecution) -> list[int]:
        """Per robot with an errand, the index of the first errand cell its staged actions
        do not reach (its cell now, then each cell they enter); a robot whose staged
        actions reach its errand's last cell is free to take the next errand from there
        (the errand is done when it gets there)."""
        model, staged, w = MODELS[self.model], x.staged_lists(), x.width
        pos, head = x.arrays["pos"].tolist(), x.arrays["head"].tolist()
        out = [0] * len(self.ids)
        for i, eid in enumerate(self.errand):
            if eid is None:
                continue
            e = self.errands[eid]
            j = e.next
            for c in walk(model, w, pos[i], head[i], staged[i]):
                if j < len(e.cells) and c == e.cells[j][1] * w + e.cells[j][0]:
                    j += 1
            if j == len(e.cells) and self.closing[i] is None:
                self.closing[i], self.errand[i] = eid, None
            out[i] = min(j, len(e.cells) - 1)
        return out

    # -- a step's parts -----------------------------------------------------------------
    def _observed(self, grid: Grid, index: dict[str, int],
                  robots: Sequence[Observation]) -> tuple[np.ndarray, np.ndarray]:
        """The observed cells ``(n, 2)`` and headings in the session's robot order."""
        given = [r.id for r in robots]
        self._every_robot(index, given)
        order = np.array([index[rid] for rid in given], np.int64)
        cells, heads = observed_states(grid, robots)
        at = np.empty_like(cells)
        at[order] = cells
        hd = np.empty_like(heads)
        hd[order] = heads
        keep = hd < 0                        # left out: the robot kept its heading
        hd[keep] = np.asarray(self.heads, np.int64)[keep]
        return at, hd

    def _every_robot(self, index: dict[str, int], given: list[str]) -> None:
        """OBSERVATION_CONFLICT unless ``given`` names every robot of the session once."""
        unknown = [rid for rid in given if rid not in index][:20]
        missing = sorted(set(self.ids) - set(given))[:20]
        if unknown or missing or len(given) != len(self.ids):
            raise ObservationConflict("a step reports every robot of the session once",
                                      {"unknown": unknown, "missing": missing,
                                       "reason": "robots"})

    def _kept(self, maps: MapSource, grid: Grid, label: str,
              at: np.ndarray) -> list[list[int]]:
        """The cells robots stand on that the map (version ``label``) blocks but that
        were free when they got there (free on the last version, or kept already): kept
        free until their robot leaves. A robot on a cell blocked before is left to
        :func:`check_observations`."""
        blocked = grid.impassable(False)
        h, w = blocked.shape
        x, y = at[:, 0], at[:, 1]
        inside = (x >= 0) & (y >= 0) & (x < w) & (y < h)
        on = np.zeros(len(at), bool)
        on[inside] = blocked[y[inside], x[inside]]
        if not on.any():
            return []
        try:
            before = blocked if label == self.map_version else \
                maps.resolve(self.map_version)[0].impassable(False)
        except PlanningError:                # the last version is gone: keep none anew
            before = blocked
        was = {tuple(c) for c in self.kept}
        return sorted([int(x[i]), int(y[i])] for i in np.flatnonzero(on)
                      if (int(x[i]), int(y[i])) in was or (before.shape == blocked.shape
                                                           and not before[y[i], x[i]]))

    def _fail_unreachable(self, sp: SessionPlanner, at: np.ndarray) -> list[dict]:
        """After a map edit: the errands whose remaining cells no robot can reach fail."""
        out = []
        for eid, e in list(self.errands.items()):
            if e.status not in ("waiting", "assigned"):
                continue
            why = sp.unreachable([tuple(c) for c in e.cells[e.next:]], at)
            if why is not None:
                robot = e.robot if e.status == "assigned" else None
                self.end(eid, "failed", f"after a map edit: {why}")
                out.append({"errand": eid, "robot": robot, "step": self.next_step,
                            "reason": why})
        return out

    def _advance(self, sp: SessionPlanner, cells: np.ndarray, heads: np.ndarray,
                 deadline: Deadline, grid: Grid) -> dict:
        """Errands progress and end, free robots take errands, and the planner gives each
        robot its actions before ``deadline``; the answer in the protocol's shape."""
        t = self.next_step
        planner = sp.planner
        vertex = planner.vertices(cells)
        fixed, renew = orders.held(self, planner, vertex, cells, heads) \
            if self.vda is not None else (None, [])
        finished = []
        for i, eid in enumerate(self.errand):
            if eid is None:
                continue
            e = self.errands[eid]
            if cells[i, 0] == e.goal[0] and cells[i, 1] == e.goal[1]:
                e.next += 1
                if e.next == len(e.cells):
                    self.end(eid, "done")
                    finished.append({"errand": eid, "robot": self.ids[i], "step": t})
        assigned: list[dict] = []
        for i, eid in take_errands(self.errand, self.errands, self.ids, planner, vertex, t,
                                   deadline.share(ASSIGN_SHARE)):
            self._give(i, eid, t, assigned)
        goals = np.full((len(self.ids), 2), -1, np.int64)
        ages = np.zeros(len(self.ids), np.float64)    # steps since each errand was given
        for i, eid in enumerate(self.errand):
            if eid is not None:
                e = self.errands[eid]
                goals[i] = e.goal
                ages[i] = t - e.assigned_step
        with sp.lock:
            first, report = planner.step(cells, heads, goals,
                                         max(0.0, deadline.remaining_ms()), fixed, ages,
                                         seed=t)
            window = first[None] if report.status == TIMED_OUT else np.concatenate(
                [first[None], planner.committed], axis=0)
        names = ACTIONS[MODELS[self.model]]
        answer = {"step": t, "robots": [{"id": rid, "actions": [names[a] for a in acts]}
                                        for rid, acts in zip(self.ids, window.T.tolist())],
                  "finished": finished, "assigned": assigned,
                  "late": report.status == TIMED_OUT, "planning_ms": round(report.ms, 3)}
        if self.vda is not None:
            answer["orders"] = orders.step_orders(self, grid, planner, window, cells, heads,
                                                  renew, t)
        self.cells = cells.tolist()
        self.heads = [int(h) for h in heads]
        self.next_step = t + 1
        return answer

    def _give(self, i: int, eid: str, t: int, out: list[dict]) -> None:
        e = self.errands[eid]
        e.status, e.robot, e.assigned_step = "assigned", self.ids[i], t
        self.errand[i] = eid
        out.append({"errand": eid, "robot": self.ids[i]})


def out_of_turn(t: int, next_step: int) -> StepConflict:
    """The STEP_CONFLICT of step ``t`` when the session's next one is ``next_step`` and
    ``t`` is neither it nor the retry of the one before."""
    return StepConflict(f"step {t} is not this session's next step ({next_step})",
                        {"step": t, "expected": next_step,
                         "reason": "stale" if t < next_step else "ahead"})


def _seen(robots: Sequence[Observation] | None, states: Sequence[dict] | None) -> str:
    """A digest of a step's observations (robots as given, or VDA 5050 state messages)."""
    told = states if states is not None else \
        [(r.id, r.cell, r.pose, r.heading) for r in robots or ()]
    return hashlib.blake2b(orjson.dumps(told), digest_size=12).hexdigest()


def heading_of(theta: float) -> int:
    """The heading (0 east, 1 south, 2 west, 3 north) nearest an angle (radians,
    counter-clockwise from the map's +x column axis: a map-frame angle less the map's
    yaw)."""
    return int(-round(theta / (np.pi / 2))) % 4


def observed_states(grid: Grid, robots: Sequence[Observation]) -> tuple[np.ndarray,
                                                                        np.ndarray]:
    """Robots' cells ``(n, 2)`` and headings from their cells or poses (-1: a robot that
    gave neither a heading nor a pose's theta). Cells are read at once when every robot
    gives whole cell numbers; poses (and anything else) go through :func:`to_cell`."""
    n = len(robots)
    heads = np.array([-1 if r.heading is None else r.heading for r in robots], np.int64)
    if all(r.cell is not None for r in robots):
        xy = np.array([(r.cell["x"], r.cell["y"]) for r in robots], np.float64).reshape(n, 2)
        if all_whole(xy, MAX_CELL):
            return xy.astype(np.int64), heads
    cells = np.empty((n, 2), np.int64)
    for k, r in enumerate(robots):
        point, frame = (r.cell, "cell") if r.cell is not None else (r.pose, "map")
        (x, y), _ = to_cell(grid, point["x"], point["y"], frame, f"robots[{r.id}]")
        cells[k] = (x, y)
        theta = None if r.pose is None else check_theta(r.pose.get("theta"),
                                                        f"robots[{r.id}].pose")
        if r.heading is None and theta is not None:
            heads[k] = heading_of(theta - grid.yaw)
    return cells, heads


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
