"""A lifelong fleet planner: every time step, one action per robot, for robots whose errands
keep coming (the League of Robot Runners' setting).

Two step planners. **By operations** (the rotation model; the bench's default): every
robot holds a sequence of actions over F/R/C/W, planned by PIBT over those operations on
heading-aware distance tables weighted by a guidance (one-way rows and columns,
:mod:`.guidance`), then improved by LNS on both cores for the rest of the budget
(:mod:`.epibt_step`, :mod:`.epibt`; the 2024 winner's EPIBT and the 2023 winner's guidance
and LNS).

**Over the cells** (``operations`` False: ``omni``, and the fleet sessions): PIBT (priority
inheritance with backtracking, Okumura et al., AIJ 2022; the fleet layer's one PIBT,
:mod:`.pibt`, as the one-shot solvers use it, turned into actions in
:mod:`.lifelong_pibt`): a robot's priority grows with the steps since it got its errand,
and it takes the free neighbour cell nearest its goal (on the goal's shared distance table,
:mod:`.goal_tables`), pushing the robot there first. In the ``rotation`` model
(:mod:`.models`) a robot whose chosen cell is not ahead turns toward it and stays, and a
robot that planned to move into the cell of one that stays waits too. Two rules keep dense
fleets from locking up: a robot leaving a dead end (:func:`.lifelong_pibt.way_out`) toward
its goal goes before every other, since the robot bound into the pocket cannot push it
out; and robots that may not follow one another never plan a cycle of moves, which none of
them could make. A step may compare rollouts of several steps and commit to a window of the
best one's joint actions, kept while the robots follow it.

Either way :func:`.models.legalise` makes every joint action legal whatever came before,
so a step never answers an invalid joint action; past its budget it answers every robot
waiting (:class:`LifelongPlanner`). A fleet session plans with one per map version
(:class:`SessionPlanner`), kept per process (:class:`SessionPlanners`). The gap to the
field's best that remains is measured in docs/BENCHMARKS.md.
"""
from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from .. import compiled
from ..clock import clock
from ..errors import InvalidRequest
from ..grid import Grid
from .epibt_step import OperationSteps
from .goal_tables import DEFAULT_BYTES, GoalTables, bytes_needed, cores
from .graph import FleetGrid, fleet_grid
from .guidance import AGAINST, build as build_guidance, check as check_guidance, \
    corridor_share
from .lifelong_pibt import DONE, TIMED_OUT, rollout, step_actions, way_out
from .models import ROTATION, apply, legalise, model_id, wait_action
from .rng import seed_state


#: the priority noise of a rollout after the first, in steps of an errand's age (the
#: noise table and the long runs: docs/BENCHMARKS.md)
NOISE = 8.0
#: the share of a step's budget the operations' LNS may run to (the rest: the check and
#: the answer)
OPERATIONS_SHARE = 0.9
#: the most robots per free cell for which operations go on to LNS over paths (a
#: ``horizon``): on random-32-32-20 it finished more errands at 12%, 18% and 24% robots
#: per cell, and fewer at 37% and 49%, where the operations' own LNS did better
#: (docs/BENCHMARKS.md)
SPARSE = 0.3
#: ``guidance`` ``auto`` plans ``lanes`` wherever at least this share of the free cells are
#: one-wide corridors (:func:`.guidance.corridor_share`), sparse fleet or not: robots that
#: meet head-on there stop each other. On warehouse_large (0.63; MR23-I-10 at 1 s) rows
#: finished 1.38x what none did in 1000 steps, and lanes 1.98x what rows did in 300;
#: random-32-32-20 (0.09) did better without one-way rows where its fleets are sparse
#: (docs/BENCHMARKS.md)
CORRIDORS = 0.3
#: ``depth`` ``auto``: (the most robots per free cell, the actions per operation), densest
#: last; denser fleets plan :data:`SHALLOW`. On random-32-32-20 (11 instances from 39% to
#: 98% robots per cell, public and generated) the best depth fell with density: 6 at 39%,
#: 5 from 44% to 59%, 4 from 63% to 76% (level with 3 at 73%), 3 at 85% and 98%
#: (docs/BENCHMARKS.md)
DEPTHS = ((0.42, 6), (0.6, 5), (0.8, 4))
#: the actions per operation of ``depth`` ``auto`` past the densest of :data:`DEPTHS`
#: (EPIBT's 17 operations)
SHALLOW = 3
#: the most robots per free cell for which ``rows`` costs its default against the flow
#: (:data:`.guidance.AGAINST`, 3); denser fleets pay :data:`CROWDED_AGAINST`. On
#: random-32-32-20 at 1 s per step, 5 finished 1.12x on MR23-I-07 (73%) and 1.11x on I-08
#: (98%), and 0.96-0.98x on I-05 (49%): there the fleet jams less as the run goes on
#: (docs/BENCHMARKS.md)
CROWDED = 0.6
#: the cost of a move against the flow of ``rows`` past :data:`CROWDED`
CROWDED_AGAINST = 5
#: the priority of a robot leaving a dead end on its way, over any errand's age: a robot
#: bound into a pocket cannot push out the one that stands in it (that one's only way is
#: the pusher's cell) and would wait at its mouth for good; the leaving one goes first
LEAVING = 1e9


def guidance_costs(kind: str, fg: FleetGrid, robots: int) -> np.ndarray:
    """The ``(vertices, 4)`` move costs of the built-in guidance ``kind`` for ``robots``
    on ``fg``: against the flow of ``rows`` :data:`CROWDED_AGAINST` past
    :data:`CROWDED` robots per free cell."""
    against = CROWDED_AGAINST if robots > CROWDED * fg.size else AGAINST
    return build_guidance(kind, fg.cells, fg.width, against)


def operation_depth(depth: int | str, robots: int, vertices: int) -> int:
    """Actions per operation: ``depth``, or for ``auto`` the first of :data:`DEPTHS` whose
    share of the ``vertices`` the ``robots`` do not pass, else :data:`SHALLOW`."""
    if depth != "auto":
        return int(depth)
    return next((d for most, d in DEPTHS if robots <= most * vertices), SHALLOW)


@dataclass
class StepReport:
    """What one step did: ``status`` DONE or TIMED_OUT (every robot waits), the moves the
    final check cancelled, the tables built, the rollouts compared, and the step's time
    in ms."""
    status: int
    cancelled: int
    tables_built: int
    ms: float
    rollouts: int = 0


class LifelongPlanner:
    """The next action of every robot, step after step, on one map.

    ``grid``: the map (or a :class:`FleetGrid`); ``model``: ``"rotation"`` or ``"omni"``;
    ``follow``: a robot may move into the cell another leaves in the same step (LoRR's
    rules; off for robots that may run late); ``table_bytes``: the bound of the shared
    distance tables. :meth:`step` takes the robots' cells ``(x, y)``, headings and goal
    cells (``(-1, -1)``: none) and answers action ids (:data:`.models.ACTIONS`).

    With ``horizon`` > 0, a step compares PIBT rollouts of that many steps (the robots'
    priorities perturbed in all but the first) for up to ``rollout_share`` of its budget
    (or exactly ``rollouts`` of them, within the whole budget: a step's answer then does
    not depend on the machine's speed) and answers the first joint action of the best one.

    With ``window`` k > 1 (at most ``horizon``) the planner commits to the best rollout's
    first k joint actions (:attr:`committed`, each legal after the one before): while the
    robots are where the window said and keep their goals, the next steps answer its next
    joint actions without planning; when one is not (it ran late) or a goal changes, the
    step plans again from the robots' observed states and commits a new window. With
    ``replan``, every step plans afresh and the window is only answered (a fleet session's
    rule: whichever replica serves a step plans it alike; docs/BENCHMARKS.md compares it
    with following the window).

    With ``operations`` (the rotation model), a step plans multi-action operations on
    heading-aware tables weighted by the ``guidance`` (:mod:`.guidance`: a built-in kind or
    the ``(vertices, 4)`` move costs of :attr:`fg`'s vertices), the window their
    first actions (at most ``depth``), then improves them by LNS on ``threads`` cores
    (which build its tables too) for the rest of its budget (:mod:`.epibt_step`;
    ``rollouts`` > 0: exactly that many LNS runs,
    the answer then the same on any machine; ``lns`` False: none; ``depth``: actions per
    operation, ``auto`` fewer the denser the fleet, :data:`DEPTHS`;
    ``throttle``: the share of robots farthest from their goals held back).
    With ``horizon`` > 0 and at most :data:`SPARSE` robots per free cell, the budget after
    the pass goes to LNS over the robots' paths across that many actions instead
    (:mod:`.horizon_lns`, the paths carried from step to step while they are followed);
    ``guidance`` ``auto``: ``lanes`` where :data:`CORRIDORS` of the cells are one-wide
    corridors, else ``none`` then and ``rows`` otherwise. Without ``operations``, PIBT over
    the cells as above.

    ``goals``: the most distinct goals a step plans for (default one per robot; the
    tables of that many must fit ``table_bytes``); a robot whose goal gets no table stands
    as if it had none.
    """

    def __init__(self, grid: Grid | FleetGrid, robots: int, model: str = "rotation", *,
                 seed: int = 0, follow: bool = True, table_bytes: int = DEFAULT_BYTES,
                 horizon: int = 0, rollout_share: float = 0.5, rollouts: int = 0,
                 window: int = 1, replan: bool = False, operations: bool = False,
                 guidance: str | np.ndarray = "none", threads: int | None = None, lns: bool = True,
                 depth: int | str = 3, throttle: float = 0.0, goals: int | None = None):
        compiled.ensure("fleet")
        self.fg = grid if isinstance(grid, FleetGrid) else fleet_grid(grid)
        self.n = int(robots)
        #: actions per operation
        self.depth = depth = operation_depth(depth, self.n, self.fg.size)
        most = depth if operations else max(1, horizon)
        if not 1 <= window <= most:
            raise ValueError(f"window must be from 1 to the {'depth' if operations else 'horizon'}"
                             f" ({most}), not {window}")
        if operations and model_id(model) != ROTATION:
            raise ValueError("operations plan the rotation model")
        self.model = model_id(model)
        self.follow = bool(follow)
        self.horizon, self.rollout_share = int(horizon), float(rollout_share)
        self.rollouts = int(rollouts)
        self.window, self.replan = int(window), bool(replan)
        #: the joint actions committed from this step on, ``(k, robots)`` (k = 0: none)
        self.committed = np.empty((0, self.n), np.int64)
        self._expected: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._cancelled = self._tried = 0     # the last step's legalised moves, rollouts
        paths = horizon if operations and lns and self.n <= SPARSE * self.fg.size else 0
        if isinstance(guidance, str) and guidance == "auto":
            guidance = "lanes" if corridor_share(self.fg.nbrs) >= CORRIDORS else \
                "none" if paths else "rows"
        #: the guidance's kind (``given``: one's own costs)
        self.guidance = guidance if isinstance(guidance, str) else "given"
        costs = None if not operations else \
            guidance_costs(guidance, self.fg, self.n) \
            if isinstance(guidance, str) else check_guidance(guidance, self.fg.size)
        self.tables = GoalTables(self.fg.nbrs, self.n if goals is None else int(goals),
                                 table_bytes, costs, cores(threads) if operations else 1)
        self.ops = OperationSteps(self.fg.nbrs, self.tables, self.n, threads, lns, depth,
                                  throttle, follow, carry=window == 1 and not replan,
                                  horizon=paths) \
            if operations else None
        self._seed, self._steps = int(seed), 0
        self.rng = seed_state(seed)
        self._goal = np.full(self.n, -2, np.int64)
        self._age = np.zeros(self.n, np.float64)
        self._tie = np.random.default_rng(seed).random(self.n)
        self._way_out = way_out(self.fg.nbrs)

    def vertices(self, cells: np.ndarray) -> np.ndarray:
        """Vertices of ``(n, 2)`` cells ``(x, y)``; -1 for ``(-1, -1)`` or a blocked cell."""
        cells = np.asarray(cells, np.int64).reshape(-1, 2)
        x, y = cells[:, 0], cells[:, 1]
        ok = (x >= 0) & (y >= 0) & (x < self.fg.width) & (y < self.fg.height)
        out = np.full(len(cells), -1, np.int64)
        out[ok] = self.fg.vertex[y[ok] * self.fg.width + x[ok]]
        return out

    def step(self, cells: np.ndarray, headings: np.ndarray, goals: np.ndarray,
             budget_ms: float, fixed: np.ndarray | None = None,
             ages: np.ndarray | None = None,
             seed: int | None = None) -> tuple[np.ndarray, StepReport]:
        """Action ids for robots at ``cells`` with ``headings`` (0 east, 1 south, 2 west,
        3 north; ignored in omni) going to ``goals``, within ``budget_ms``. ``fixed``: per
        robot an action id it does whatever is answered (a move released to it before, into
        a cell no robot stands on), or -1; the answer keeps them, late or not. ``ages``:
        the steps each robot has had its goal, its priority (default: counted here, from
        the goals each step gives; a fleet session gives its own, the same on every
        replica). ``seed``: the step's random state starts from it (a fleet session's
        step number: every replica draws alike); default: it goes on from the last
        step's."""
        t0 = time.perf_counter()
        if seed is not None:
            self.rng = seed_state(seed)
        deadline = t0 + budget_ms / 1000.0
        pos = self.vertices(cells)
        if len(pos) != self.n or (pos < 0).any():
            bad = np.flatnonzero(pos < 0)[:5].tolist()
            raise ValueError(f"{len(pos)} robots for a planner of {self.n}, or robots off "
                             f"the free cells: {bad}")
        head = np.asarray(headings, np.int64) % 4
        fixed = np.full(self.n, -1, np.int64) if fixed is None else \
            np.asarray(fixed, np.int64)
        pinned = fixed >= 0
        goal = self.vertices(goals)
        fresh = goal != self._goal
        self._goal = goal
        if ages is not None:
            self._age = np.asarray(ages, np.float64).copy()
        else:
            self._age[fresh] = 0.0
            self._age[~fresh & (goal >= 0)] += 1.0
            self._age[goal == pos] = 0.0
        built = self.tables.built
        self._cancelled = self._tried = 0
        self._steps += 1
        if self.replan or not self._on_window(pos, head, goal) or \
                (self.committed[0][pinned] != fixed[pinned]).any():
            self.committed = self._plan(pos, head, goal, fixed, t0, budget_ms, deadline) \
                if self.ops is None else self._plan_operations(
                    pos, head, goal, fixed, budget_ms,
                    t0 + OPERATIONS_SHARE * budget_ms / 1000.0,
                    self._seed * 1000003 + self._steps if seed is None else seed)
        actions = self.committed[0].copy() if len(self.committed) else \
            np.full(self.n, wait_action(self.model), np.int64)
        status = DONE if len(self.committed) else TIMED_OUT
        if clock() > deadline:                   # late (or stopped): everyone waits
            actions[:] = wait_action(self.model)
            self.committed = self.committed[:0]
            status = TIMED_OUT
        actions[pinned] = fixed[pinned]
        self._advance(pos, head, goal, actions)
        if self.ops is not None:
            if status == TIMED_OUT:
                self.ops.forget()
            self.ops.expect(*self._expected[:2])
        return actions, StepReport(int(status), int(self._cancelled),
                                   self.tables.built - built,
                                   (time.perf_counter() - t0) * 1000.0, self._tried)

    def _on_window(self, pos, head, goal) -> bool:
        """True when a committed joint action remains and the robots stand where the window
        put them, with the goals it was planned for."""
        self._cancelled = self._tried = 0
        if len(self.committed) == 0 or self._expected is None:
            return False
        want_pos, want_head, want_goal = self._expected
        return bool((want_pos == pos).all() and (want_goal == goal).all()
                    and (self.model != ROTATION or (want_head == head).all()))

    def _advance(self, pos, head, goal, actions) -> None:
        """Where the robots will be after ``actions`` (what the next step expects), and
        the window moved on by one joint action."""
        nxt_pos, nxt_head = apply(self.model, self.fg.nbrs, pos, head, actions)
        self._expected = (nxt_pos, nxt_head, goal.copy())
        self.committed = self.committed[1:]

    def _plan(self, pos, head, goal, fixed, t0, budget_ms, deadline) -> np.ndarray:
        """A new window from the observed states: ``(k, robots)`` joint actions (none when
        the budget ran out)."""
        slot = self.tables.slots(goal, deadline - 0.25 * budget_ms / 1000.0)
        prio = self._age + self._tie + LEAVING * self._leaving(pos, slot)
        if self.horizon > 0:
            window, self._tried = self._best_rollout(
                pos, head, slot, prio, fixed, t0 + self.rollout_share * budget_ms / 1000.0,
                deadline)
            if self._tried:     # a rollout's joint actions were legalised as they were made
                return window
        actions = np.empty(self.n, np.int64)
        status, self._cancelled = step_actions(
            self.model, self.fg.nbrs, pos, head, slot, self.tables.slab,
            self.tables.unreachable, np.argsort(-prio, kind="stable"), self.rng, self.follow,
            deadline, fixed, actions)
        return actions[None] if status == DONE else np.empty((0, self.n), np.int64)

    def _plan_operations(self, pos, head, goal, fixed, budget_ms, deadline,
                         seed) -> np.ndarray:
        """A new window by operations (:attr:`ops`), each joint action checked legal after
        the one before: ``(k, robots)`` (cut after a joint action the check changed). The
        tables built first leave the time of the last step's pass, which no deadline cuts
        short (10,000 robots: about 0.45 s), and at least a quarter of the budget (half at
        the first step)."""
        budget_s = budget_ms / 1000.0
        last = self.ops.pass_s
        reserve = 0.5 * budget_s if last is None else max(0.25 * budget_s, last)
        slot = self.tables.slots(goal, max(deadline - reserve, 1e-9))   # 0: no deadline
        window = self.ops.step(pos, head, goal, slot, deadline, seed, self.rollouts,
                               fixed if (fixed >= 0).any() else None, self.window)
        self._tried = self.ops.lns_runs
        p, h = pos, head
        for k in range(len(window)):
            self._cancelled = legalise(self.model, self.fg.nbrs, p, h, window[k],
                                       self.follow)
            if self._cancelled:
                self.ops.forget()
                return window[:k + 1]
            p, h = apply(self.model, self.fg.nbrs, p, h, window[k])
        return window

    def _leaving(self, pos, slot) -> np.ndarray:
        """The robots in a dead end whose way to their goal leads out of it."""
        out = self._way_out[pos]
        go = (out >= 0) & (slot >= 0)
        s, slab = slot[go], self.tables.slab
        go[go] = slab[s, out[go]] < slab[s, pos[go]]
        return go

    def _best_rollout(self, pos, head, slot, prio, fixed, until, deadline):
        """The first ``window`` joint actions of the best rollout started before
        ``until``, or of the best of :attr:`rollouts` (0 tried when none finished)."""
        best = np.empty((self.window, self.n), np.int64)
        best_score, tried = -np.inf, 0
        first = np.empty((self.window, self.n), np.int64)
        noise = np.random.default_rng(int(self.rng[0] % (1 << 32)))
        while (tried < self.rollouts) if self.rollouts else \
                (tried == 0 or time.perf_counter() < until):
            p = prio if tried == 0 else prio + noise.random(self.n) * NOISE
            order = np.argsort(-p, kind="stable")
            score = rollout(self.model, self.fg.nbrs, pos, head, slot, self.tables.slab,
                            self.tables.unreachable, order, self.rng, self.follow,
                            self.horizon, deadline, fixed, first)
            if score == -np.inf:
                break
            tried += 1
            if score > best_score:
                best_score = score
                best[:] = first
        return best, tried


#: rollout steps a fleet session's planner looks ahead (at least the window)
HORIZON = 5


class SessionPlanner:
    """The planner of one session on one map version, with the regions of its free
    cells (``regions[y, x]``: 0 blocked, else the connected part's label); ``lock``: one
    step at a time plans with it. Robots never follow one another in a step, in either
    kind of session: one that executes by dependencies (:mod:`.session_execution`) lets a
    robot into a cell only once the one before has left it, so following in a step runs
    no faster there, and a rotating cycle (legal when robots follow) would never start:
    its robots would stand for good (docs/BENCHMARKS.md). It plans by PIBT over the
    cells, not by operations: under a session's rules (no following, every step afresh,
    the pool's nearest errands) operations finished 0.57-0.95x its errands, and their
    arrays grow as 3^depth per robot (docs/BENCHMARKS.md)."""

    def __init__(self, grid: Grid, robots: int, model: str, window: int,
                 kept: tuple[tuple[int, int], ...], rollouts: int, table_bytes: int):
        from scipy import ndimage      # the fleet layer's: the planner alone runs without it

        fg = fleet_grid(grid, kept=kept)
        check_tables(fg.size, robots, table_bytes)
        self.regions, _ = ndimage.label(~fg.blocked)
        self.planner = LifelongPlanner(fg, robots, model, follow=False,
                                       table_bytes=table_bytes,
                                       horizon=max(HORIZON, window), window=window,
                                       replan=True, rollouts=rollouts)
        self.lock = threading.Lock()

    def unreachable(self, cells: list[tuple[int, int]], robots: np.ndarray) -> str | None:
        """Why an errand's ``cells`` cannot be reached from robots at ``robots`` (``(n, 2)``
        x, y), or None: a cell off the free cells, or cells apart from each other or from
        every robot."""
        h, w = self.regions.shape
        marks = set()
        for x, y in cells:
            if not (0 <= x < w and 0 <= y < h) or self.regions[y, x] == 0:
                return f"cell {(x, y)} is blocked or outside the map"
            marks.add(int(self.regions[y, x]))
        if len(marks) > 1:
            return "its cells are not connected to each other"
        if not (self.regions[robots[:, 1], robots[:, 0]] == marks.pop()).any():
            return "no robot can reach its cells"
        return None


class SessionPlanners:
    """Planners by ``(session id, map version, kept cells)``, the least recently used
    dropped past ``size``, and any unused for ``idle_s`` seconds (the sessions' idle
    expiry: what an expired session held is freed as a deleted one's is); a session's is
    made on the first step a process serves."""

    def __init__(self, size: int = 16, table_bytes: int = DEFAULT_BYTES,
                 idle_s: float = math.inf):
        self.size, self.table_bytes, self.idle_s = size, table_bytes, idle_s
        self._items: OrderedDict[tuple, tuple[SessionPlanner, float]] = OrderedDict()
        self._graphs: OrderedDict[tuple, tuple[FleetGrid, float]] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, fid: str, version: str, grid: Grid, model: str, window: int,
            robots: int, kept: tuple[tuple[int, int], ...] = (),
            rollouts: int = 0) -> SessionPlanner:
        key = (fid, version, kept)
        with self._lock:
            self._sweep()
            item = self._items.get(key)
            if item is not None:
                self._items[key] = (item[0], time.monotonic())
                self._items.move_to_end(key)
                return item[0]
        sp = SessionPlanner(grid, robots, model, window, kept, rollouts, self.table_bytes)
        with self._lock:
            for k in [k for k in self._items if k[0] == fid]:
                del self._items[k]                     # the session's older versions
            self._items[key] = (sp, time.monotonic())
            while len(self._items) > self.size:
                self._items.popitem(last=False)
        return sp

    def graph(self, fid: str, version: str, grid: Grid,
              kept: tuple[tuple[int, int], ...] = ()) -> FleetGrid:
        """The fleet graph of session ``fid`` on ``version`` with ``kept`` cells: its
        planner's when one is held, else one made for it (a progress call needs no
        planner), kept as planners are."""
        key = (fid, version, kept)
        with self._lock:
            self._sweep()
            held = self._items.get(key)
            if held is not None:
                return held[0].planner.fg
            made = self._graphs.get(key)
            if made is not None:
                self._graphs[key] = (made[0], time.monotonic())
                self._graphs.move_to_end(key)
                return made[0]
        fg = fleet_grid(grid, kept=kept)
        with self._lock:
            self._graphs[key] = (fg, time.monotonic())
            while len(self._graphs) > self.size:
                self._graphs.popitem(last=False)
        return fg

    def drop(self, fid: str) -> None:
        """Free session ``fid``'s planners (it ended, or expired)."""
        with self._lock:
            for items in (self._items, self._graphs):
                for k in [k for k in items if k[0] == fid]:
                    del items[k]

    def held(self) -> int:
        """How many planners are kept."""
        return len(self._items)

    def _sweep(self) -> None:
        until = time.monotonic() - self.idle_s
        for items in (self._items, self._graphs):
            while items and next(iter(items.values()))[1] < until:
                items.popitem(last=False)              # the least recently used first


def check_tables(vertices: int, robots: int, table_bytes: int) -> None:
    """INVALID_REQUEST unless a distance table per robot fits ``table_bytes``
    (:func:`planner_core.fleet.goal_tables.bytes_needed`)."""
    need = bytes_needed(vertices, robots)
    if need > table_bytes:
        raise InvalidRequest(
            f"{robots} robots on {vertices} free cells need {need} bytes of distance "
            f"tables, more than the {table_bytes} a session may hold: fewer robots, or a "
            "smaller map", {"robots": robots, "cells": vertices, "bytes": need,
                            "max_bytes": table_bytes})
