"""An entry for the League of Robot Runners 2026 start-kit (v3.1.0, its Python interface):
the project's planner, task scheduler and executor behind the kit's three classes.

The kit runs one loop at two rates. About once a second (``planCommTimeLimit``) it calls
the entry: the scheduler (:class:`KitScheduler`), then the planner (:class:`KitPlanner`),
from the states the executor predicted; meanwhile, every tick (``actionMoveTimeLimit``),
the executor (:class:`KitExecutor`) answers GO or STOP for every robot, and an action
takes ``agentCounter`` ticks unless a robot is held (its random delays). When the entry
answers, the executor stages the plan. ``planner lorr entry DIR`` writes the three files
the kit loads, each naming a class here.

- The planner is :class:`.fleet.lifelong.LifelongPlanner` (operations with LNS and the
  ``rows`` guidance; PIBT over the cells where heading-aware tables do not fit), asked for
  the window the executor stages, from the predicted states, every step planned afresh.
  Where even tables over the cells for every robot do not fit, only as many robots have
  tasks at once as tables fit (:attr:`Site.active`).
- The executor is :class:`.fleet.execution.DependencyExecutor`: a robot enters a cell
  only after the robots planned there before it have left, so robots follow one another
  and a late one holds up only those behind it.
- The scheduler matches free robots, and those whose task is not yet opened, to the
  revealed tasks at least total cost: the way to a task's first errand on the planner's
  tables plus the task's own length (:func:`.fleet.errands.assign_nearest`; large
  fleets nearest first, :func:`nearest_first`). A task stays with the robot that opened
  it (the kit's rule). It waits for the ticks the kit runs while the entry starts (they
  end before the entry's answer is due) and follows them, and the executor holds for the
  last of them the robots that would do an errand in it, so the scheduler never names a
  task that finished meanwhile, nor plans for an errand already done.

One :class:`Site` per process holds what the three share: the map's graph, the planner,
the executor and each robot's errands as the ticks show them.
"""
from __future__ import annotations

import os
import sysconfig
import threading
import time
from pathlib import Path

import numpy as np

from .fleet.errands import assign_nearest
from .fleet.execution import DependencyExecutor
from .fleet.goal_tables import bytes_needed, path_moves
from .fleet.graph import fleet_grid
from .fleet.lifelong import LifelongPlanner, guidance_costs
from .fleet.models import F, W
from .grid import Grid

#: the share of the entry's time limit the planner plans to (the rest: the answer, the
#: kit's conversion of it, and the executor's ticks taking the interpreter)
PLANNER_SHARE = 0.8
#: the longest the scheduler waits for the kit's ticks, a share of its time limit
WAIT_SHARE = 0.4
#: the most robots whose tasks the scheduler matches at once (free ones and those whose
#: task is not yet opened; beyond, the free ones alone): scipy's assignment grows as n³
REASSIGN_MOST = 1000
#: the bound of the distance tables (bytes): the kit's machine runs the entry alone
TABLE_BYTES = 4 << 30
#: the most robot-task pairs the scheduler weighs by the tables and matches at least total
#: cost (scipy's assignment); past it (or past the tables' room), by Manhattan distance,
#: nearest first
MATCH_MOST = 1_000_000
#: actions per operation of the planner
DEPTH = 6
#: the variable naming a file to which each entry call's time (ms, from the scheduler's
#: start to the plan's answer) is appended, a line each (the bench's plan times)
PLAN_TIMES_ENV = "PLANNER_KIT_PLAN_TIMES"


class Site:
    """What the planner, the scheduler and the executor of one run share.

    ``env``: the kit's ``SharedEnvironment`` (the planner's or the executor's: the map and
    its timing are the same)."""

    def __init__(self, env, guidance: str = "rows"):
        self.rows, self.cols, self.n = int(env.rows), int(env.cols), int(env.num_of_agents)
        blocked = np.asarray(env.map, np.int64).reshape(self.rows, self.cols) != 0
        self.fg = fleet_grid(Grid(blocked))
        tick_ms = float(env.action_time)
        #: joint actions of a plan the executor stages (the kit's default executor's rule)
        self.window = int(float(env.min_planner_communication_time)
                          // (tick_ms * float(env.max_counter))) + 1
        costs = guidance_costs(guidance, self.fg, self.n)
        # the tables of twice the robots (the scheduler's tasks too) for operations, else
        # over the cells (the kit's machine is the planner's alone); where even those do
        # not fit, as many robots have tasks at once as tables fit
        moves = path_moves(self.fg.nbrs)
        self.operations = bytes_needed(self.fg.size, 2 * self.n, costs, moves) <= TABLE_BYTES
        #: the most robots with tasks at once
        self.active = min(self.n, TABLE_BYTES // bytes_needed(self.fg.size, 1, moves=moves))
        window = min(self.window, DEPTH)
        # robots plan not to follow one another in a step: the executor lets a robot into
        # a cell only once the one before has left it, so following runs no faster, and a
        # rotating cycle (legal when robots follow) would never start (docs/BENCHMARKS.md)
        self.planner = LifelongPlanner(
            self.fg, self.n, "rotation", operations=self.operations, guidance=guidance,
            window=window, replan=True, depth=DEPTH, follow=False,
            table_bytes=TABLE_BYTES) if self.operations else \
            LifelongPlanner(self.fg, self.n, "rotation", horizon=window, window=window,
                            replan=True, follow=False, table_bytes=TABLE_BYTES,
                            goals=self.active)
        self.executor: DependencyExecutor | None = None
        #: per robot: its task (-1: none) and that task's errands still to do (locations)
        self.task = np.full(self.n, -1, np.int64)
        self.errands: list[list[int]] = [[] for _ in range(self.n)]
        self._pending: tuple[np.ndarray, list[list[int]]] | None = None
        self.finished: set[int] = set()          # tasks finished since the last schedule
        self.adopted = self.task.copy()          # the tasks as the last plan was staged
        self.tick_ms = tick_ms
        self.comm_ms = float(env.min_planner_communication_time)
        self.staged_plans = 0
        self.launched = time.perf_counter()
        self._remain = self.comm_ms              # the kit's count down to the next plan
        self._last_tick: float | None = None
        self._followed = -1                      # the last timestep whose states were seen
        self._read: tuple[np.ndarray, np.ndarray] | None = None
        #: set when the last tick before the next plan is staged has started
        self.ticks_over = threading.Event()

    def read_states(self, states) -> tuple[np.ndarray, np.ndarray]:
        """Locations and orientations of the kit's ``states`` (the planner's: the
        predicted ones), read once per call of the entry: the scheduler reads them, the
        planner takes them (it reads them itself behind the kit's own scheduler)."""
        self._read = _states(states)
        return self._read

    def take_states(self, states) -> tuple[np.ndarray, np.ndarray]:
        """What :meth:`read_states` read this call, or ``states`` read now."""
        read, self._read = self._read, None
        return read if read is not None else _states(states)

    def vertices(self, locations: np.ndarray) -> np.ndarray:
        """The graph's vertices of the kit's locations (``row * cols + col``)."""
        return self.fg.vertex[np.asarray(locations, np.int64)]

    def locations(self, vertices: np.ndarray) -> np.ndarray:
        """The kit's locations of the graph's vertices."""
        return self.fg.cells[np.asarray(vertices, np.int64)]

    def follow_tasks(self, locations: np.ndarray, timestep: int) -> None:
        """The states of ``timestep`` (once each): a robot on its next errand's location
        has done it (the kit's rule, one errand a tick); its task is finished when none is
        left."""
        if timestep <= self._followed:
            return
        self._followed = timestep
        for i in np.flatnonzero(self.task >= 0).tolist():
            todo = self.errands[i]
            if todo and todo[0] == locations[i]:
                todo.pop(0)
                if not todo:
                    self.finished.add(int(self.task[i]))
                    self.task[i] = -1

    def propose(self, task: np.ndarray, errands: list[list[int]]) -> None:
        """The schedule the scheduler answered; it holds from the next staged plan on."""
        self._pending = (task, errands)

    def staged(self) -> None:
        """The kit adopted the entry's answer: its schedule holds from now."""
        if self._pending is not None:
            self.task, self.errands = self._pending
            self._pending = None
        self.adopted = self.task.copy()
        self._remain, self._last_tick = self.comm_ms, None
        self.ticks_over.clear()
        self.staged_plans += 1

    def last_tick(self) -> bool:
        """Called as a tick starts: True when it is (by the kit's count, which charges a
        tick's whole ticks of wall time) the last before the next plan is staged."""
        now = time.perf_counter()
        took = 1.0
        if self._last_tick is not None:
            took = max(1.0, np.ceil(1000.0 * (now - self._last_tick) / self.tick_ms))
            self._remain -= took * self.tick_ms
        self._last_tick = now
        last = self._remain <= took * self.tick_ms
        if last:
            self.ticks_over.set()
        return last

    def holds(self, ex: DependencyExecutor) -> np.ndarray:
        """Robots whose next forward move ends on their next errand: held for the last
        tick, so that no errand is done between the scheduler's look and the plan."""
        out = np.zeros(self.n, bool)
        for i in np.flatnonzero(self.task >= 0).tolist():
            if self.errands[i] and ex.count[i] and ex.staged[i, 0] == F:
                out[i] = self.fg.cells[self.fg.nbrs[ex.pos[i], ex.head[i]]] == \
                    self.errands[i][0]
        return out

    def correct(self, schedule, pool) -> None:
        """Take the kit's ``schedule`` as the plan was staged where it differs from the
        one answered (the kit corrected it: it counts an error), with the errands its
        ``pool`` says are left."""
        kit = np.asarray(list(schedule), np.int64)
        for i in np.flatnonzero(kit != self.adopted).tolist():
            t = int(kit[i])
            self.task[i] = t
            self.errands[i] = [] if t < 0 else \
                [int(x) for x in pool[t].locations][int(pool[t].idx_next_loc):]

    def goals(self, locations: np.ndarray) -> np.ndarray:
        """Each robot's goal location (-1: none) from its ``locations`` (the predicted
        ones): its next errand, or the one after when it will stand on that one."""
        task, errands = self._pending if self._pending is not None else \
            (self.task, self.errands)
        out = np.full(self.n, -1, np.int64)
        for i in np.flatnonzero(task >= 0).tolist():
            todo = errands[i]
            k = 1 if len(todo) > 1 and todo[0] == locations[i] else 0
            if todo:
                out[i] = todo[k]
        return out


_site: Site | None = None
_site_lock = threading.Lock()


def site(env) -> Site:
    """This process's :class:`Site`, made from ``env`` the first time (the kit initialises
    the entry and the executor on two threads at once)."""
    global _site
    with _site_lock:
        if _site is None or _site.n != int(env.num_of_agents):
            _site = Site(env)
        return _site


def _states(states) -> tuple[np.ndarray, np.ndarray]:
    """Locations and orientations of the kit's states."""
    pairs = np.array([(s.location, s.orientation) for s in states], np.int64).reshape(-1, 2)
    return pairs[:, 0], pairs[:, 1]


def nearest_first(robots: np.ndarray, tasks: np.ndarray, extra: np.ndarray,
                  cols: int) -> list[tuple[int, int]]:
    """``(robot index, task index)`` pairs, each robot in turn taking the task whose first
    location (``tasks``) is nearest it (Manhattan, plus the task's ``extra``): for
    fleets too large for scipy's assignment."""
    rx, ry = robots % cols, robots // cols
    tx, ty = tasks % cols, tasks // cols
    taken = np.zeros(len(tasks), bool)
    pairs = []
    for r in range(len(robots)):
        if taken.all():
            break
        d = np.abs(tx - rx[r]) + np.abs(ty - ry[r]) + extra
        d[taken] = np.inf
        k = int(np.argmin(d))
        taken[k] = True
        pairs.append((r, k))
    return pairs


class KitScheduler:
    """The kit's ``pyTaskScheduler``: ``plan`` answers a task id (or -1) per robot."""

    def __init__(self):
        self.env = None
        #: per revealed task: its errands (locations) and its length from the first to
        #: the last (Manhattan, in moves)
        self._tasks: dict[int, tuple[list[int], float]] = {}

    def initialize(self, preprocess_time_limit: int) -> None:
        site(self.env)

    def plan(self, time_limit: int) -> list[int]:
        s = site(self.env)
        s.launched = t0 = time.perf_counter()
        if s.executor is not None and s.staged_plans:
            s.ticks_over.wait(WAIT_SHARE * time_limit / 1000.0)
        pool = self.env.task_pool
        s.correct(self.env.curr_task_schedule, pool)
        task, errands = s.task.copy(), [list(e) for e in s.errands]
        free_tasks = self._free_tasks(pool, s.finished)
        s.finished.clear()
        free = np.flatnonzero(task < 0)[:max(0, s.active - int((task >= 0).sum()))]
        unopened = [i for i in np.flatnonzero(task >= 0).tolist()
                    if len(errands[i]) == len(self._tasks[int(task[i])][0])]
        if len(free) + len(unopened) <= REASSIGN_MOST:     # their tasks may change hands
            free_tasks += [int(task[i]) for i in unopened]
            task[unopened] = -1
            free = np.concatenate([free, np.array(unopened, np.int64)])
        where, _ = s.read_states(self.env.curr_states)
        if len(free) and free_tasks:
            for r, k in self._match(s, where[free], free_tasks,
                                    t0 + 0.3 * time_limit / 1000.0):
                i, tid = int(free[r]), free_tasks[k]
                task[i], errands[i] = tid, list(self._tasks[tid][0])
        s.propose(task, errands)
        return task.tolist()

    def _free_tasks(self, pool, finished: set[int]) -> list[int]:
        """The revealed tasks no robot holds (nor finished since the kit's look); the
        errands of new tasks noted, of gone ones forgotten."""
        out = []
        for tid in pool:
            t = pool[tid]
            if tid not in self._tasks:
                loc = [int(x) for x in t.locations]
                self._tasks[tid] = (loc, _length(loc, int(self.env.cols)))
            if t.agent_assigned == -1 and t.idx_next_loc == 0 and tid not in finished:
                out.append(int(tid))
        for tid in [t for t in self._tasks if t not in pool]:
            del self._tasks[tid]
        return out

    def _match(self, s: Site, where: np.ndarray, tasks: list[int],
               deadline: float) -> list[tuple[int, int]]:
        """``(robot index, task index)`` pairs for robots at ``where`` (locations): least
        total cost on the planner's tables, or nearest first past their room."""
        firsts = np.array([self._tasks[t][0][0] for t in tasks], np.int64)
        extra = np.array([self._tasks[t][1] for t in tasks])
        if len(where) * len(firsts) <= MATCH_MOST and \
                len(firsts) + s.n <= s.planner.tables.capacity:
            return assign_nearest(s.planner.tables, s.vertices(where), s.vertices(firsts),
                                  extra=extra, deadline=deadline)
        return nearest_first(where, firsts, extra, s.cols)


def _length(locations: list[int], cols: int) -> float:
    """A task's length from its first errand to its last (Manhattan, in moves)."""
    loc = np.asarray(locations, np.int64)
    return float((np.abs(np.diff(loc % cols)) + np.abs(np.diff(loc // cols))).sum())


class KitPlanner:
    """The kit's ``pyMAPFPlanner``: ``plan`` answers each robot's actions for the window
    (action ids: 0 forward, 1 clockwise, 2 counter-clockwise, 3 wait)."""

    def __init__(self):
        self.env = None

    def initialize(self, preprocess_time_limit: int) -> None:
        site(self.env)

    def plan(self, time_limit: int) -> list[list[int]]:
        s = site(self.env)
        loc, ori = s.take_states(self.env.curr_states)
        goals = s.goals(loc)
        spent = time.perf_counter() - s.launched
        budget = max(1.0, PLANNER_SHARE * time_limit - 1000.0 * spent)
        cells = np.stack([loc % s.cols, loc // s.cols], 1)
        gcells = np.where(goals[:, None] >= 0,
                          np.stack([goals % s.cols, goals // s.cols], 1), -1)
        first, _ = s.planner.step(cells, ori, gcells, budget)
        window = np.concatenate([first[None], s.planner.committed]).T.tolist()
        times = os.environ.get(PLAN_TIMES_ENV)
        if times:
            with open(times, "a") as f:
                f.write(f"{1000.0 * (time.perf_counter() - s.launched):.1f}\n")
        return window


class KitExecutor:
    """The kit's ``pyExecutor``: ``process_new_plan`` stages a plan and answers the
    predicted states; ``next_command`` answers GO (0) or STOP (1) per robot."""

    def __init__(self):
        self.env = None

    def initialize(self, preprocess_time_limit: int) -> None:
        site(self.env)

    def _observe(self, s: Site) -> np.ndarray:
        """Apply the actions the robots finished since the last look (a robot's state
        changes when it finishes one) and follow their errands; GO per robot."""
        loc, ori = _states(self.env.system_states)
        v = s.vertices(loc)
        if s.executor is None:
            s.executor = DependencyExecutor(s.fg.nbrs, v, ori, s.window)
        ex = s.executor
        go = ex.tick(((ex.pos != v) | (ex.head != ori % 4)).astype(np.int64))
        s.follow_tasks(loc, int(self.env.system_timestep))
        return go

    def process_new_plan(self, sync_time_limit: int, plan, staged_actions) -> list:
        import MAPF
        s = site(self.env)
        self._observe(s)
        ex = s.executor
        w = s.window
        rows = np.full((s.n, w), W, np.int64)
        for i, acts in enumerate(plan.actions):
            a = [int(x) for x in acts[:w]]
            rows[i, :len(a)] = a
        before = ex.count.copy()
        after = ex.adopt(rows.T)
        names = (MAPF.Action.FW, MAPF.Action.CR, MAPF.Action.CCR, MAPF.Action.W)
        for i in np.flatnonzero(after != before).tolist():
            if after[i] < before[i]:
                del staged_actions[i][int(after[i]):]
            else:
                for a in ex.staged[i, before[i]:after[i]].tolist():
                    staged_actions[i].append(names[a])
        s.staged()
        pv, ph = ex.predicted
        return [MAPF.State(int(c), -1, int(h))
                for c, h in zip(s.locations(pv).tolist(), ph.tolist())]

    def next_command(self, exec_time_limit: int) -> list[int]:
        s = site(self.env)
        go = self._observe(s)
        if s.last_tick():
            go &= ~s.holds(s.executor)
        return np.where(go, 0, 1).tolist()


#: the kit's entry files: (folder under ``python/``, module and class name, our class)
ENTRY_FILES = (("user_planner", "pyMAPFPlanner", "KitPlanner"),
               ("user_scheduler", "pyTaskScheduler", "KitScheduler"),
               ("user_executor", "pyExecutor", "KitExecutor"))


def write_entry(folder: str | os.PathLike) -> list[Path]:
    """Write the kit's three entry files under ``folder/python/`` (the kit runs from
    ``folder``), each importing its class from this module of this installation."""
    root = Path(__file__).resolve().parent.parent
    sitedir = sysconfig.get_paths()["purelib"]
    out = []
    for sub, module, cls in ENTRY_FILES:
        path = Path(folder) / "python" / sub / f"{module}.py"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(
            f'"""The kit\'s {module}: {cls} of the path-planning service (written by '
            f'`planner lorr entry`)."""\n'
            "import site\nimport sys\n\n"
            f"sys.path.insert(0, {str(root)!r})\nsite.addsitedir({sitedir!r})\n\n"
            f"from planner_core.lorr_kit import {cls} as {module}  # noqa: E402,F401\n")
        out.append(path)
    return out
