"""A stand-in for the League of Robot Runners 2026 start-kit (v3.1.0) around Python entries,
written from the kit's code (``CompetitionSystem.cpp``, ``Simulator.cpp``,
``ActionModel.cpp``, ``TaskManager.cpp``, ``MAPFbinding.cpp``) and sharing nothing with the
entry it runs: the ``MAPF`` module, the two shared environments, and the two-rate loop (the
entry on a thread while the main thread runs the ticks; actions of ``counter`` ticks;
random delays). It is stricter than the kit on safety: two robots holding one cell (a
moving robot holds the cell it leaves and the one it enters) count as an overlap, where
the kit would judge the robots' squares.

``run`` answers what the kit counts: tasks finished, schedule errors (the kit's rules),
staged actions that are not a prefix of the previous ones and the plan's (the kit's
validation), and overlaps.
"""
from __future__ import annotations

import enum
import math
import sys
import threading
import time
import types

import numpy as np


class Action(enum.IntEnum):
    FW = 0
    CR = 1
    CCR = 2
    W = 3
    NA = 4


class ExecutionCommand(enum.IntEnum):
    GO = 0
    STOP = 1


class State:
    def __init__(self, location=-1, timestep=-1, orientation=-1):
        self.location, self.timestep, self.orientation = location, timestep, orientation
        self.counter = 0                     # ticks into the action under way
        self.current = Action.NA
        self.delay = 0                       # ticks of delay left


class Task:
    def __init__(self, task_id, locations, t_revealed):
        self.task_id, self.locations, self.t_revealed = task_id, list(locations), t_revealed
        self.idx_next_loc, self.agent_assigned = 0, -1


class Plan:
    def __init__(self, actions):
        self.actions = actions


def mapf_module() -> types.ModuleType:
    m = types.ModuleType("MAPF")
    m.Action, m.ExecutionCommand, m.State, m.Task = Action, ExecutionCommand, State, Task
    m.pair_first = lambda p: p[0]
    m.pair_second = lambda p: p[1]
    return m


class Env:
    """The fields of the kit's ``SharedEnvironment`` that entries read."""

    def __init__(self, blocked, n, comm_ms, tick_ms, counter):
        self.rows, self.cols = blocked.shape
        self.map = blocked.astype(int).ravel().tolist()
        self.num_of_agents = n
        self.min_planner_communication_time, self.action_time = comm_ms, tick_ms
        self.max_counter = counter
        self.curr_states, self.system_states, self.start_states = [], [], []
        self.goal_locations = [[] for _ in range(n)]
        self.task_pool, self.new_tasks, self.new_freeagents = {}, [], []
        self.curr_task_schedule = [-1] * n
        self.staged_actions = [[] for _ in range(n)]
        self.curr_timestep = self.system_timestep = 0


def _copy(s: State) -> State:
    c = State(s.location, s.timestep, s.orientation)
    c.counter, c.current, c.delay = s.counter, s.current, s.delay
    return c


class Kit:
    """One run: ``blocked`` (bool ``[row, col]``), ``starts`` (locations), ``tasks``
    (lists of locations, revealed in order, endlessly), ``p_delay`` the chance a robot is
    delayed at a tick for 1 to ``max_delay`` ticks; the entry gets ``plan_ms`` a call."""

    def __init__(self, blocked, starts, tasks, *, reveal=1.5, counter=3, p_delay=0.0,
                 max_delay=10, seed=0, comm_ms=1000, tick_ms=100, plan_ms=200):
        self.blocked = np.asarray(blocked, bool)
        self.n = len(starts)
        self.cols = self.blocked.shape[1]
        self.moves = (1, self.cols, -1, -self.cols)
        self.tasks, self.reveal = [list(t) for t in tasks], int(reveal * self.n)
        self.counter, self.p_delay, self.max_delay = counter, p_delay, max_delay
        self.rng = np.random.default_rng(seed)
        self.comm_ms, self.tick_ms, self.plan_ms = comm_ms, tick_ms, plan_ms
        self.states = [State(int(s), 0, 0) for s in starts]
        self.predicted = [_copy(s) for s in self.states]
        self.staged = [[] for _ in range(self.n)]
        self.ongoing: dict[int, Task] = {}
        self.next_task = 0
        self.assignment = [-1] * self.n
        self.proposed = [-1] * self.n
        self.plan = [[] for _ in range(self.n)]
        self.new_tasks, self.new_free = [], list(range(self.n))
        self.finished = self.overlaps = self.prefix_errors = self.timestep = 0
        self.schedule_errors: list[str] = []
        self._reveal()

    # the task manager
    def _reveal(self):
        while len(self.ongoing) < self.reveal:
            t = Task(self.next_task, self.tasks[self.next_task % len(self.tasks)],
                     self.timestep)
            self.ongoing[t.task_id] = t
            self.new_tasks.append(t.task_id)
            self.next_task += 1

    def _set_assignment(self, proposal):
        seen = {}
        for i, t in enumerate(proposal):
            if t != -1 and t not in self.ongoing:
                self.schedule_errors.append(f"task {t} of robot {i} already finished")
                proposal[i] = t = -1
            if t != -1 and t in seen:
                self.schedule_errors.append(f"task {t} given to robots {seen[t]} and {i}")
                proposal[i] = t = -1
            cur = self.assignment[i]
            if cur != -1 and self.ongoing[cur].idx_next_loc > 0 and t != cur:
                self.schedule_errors.append(f"robot {i} taken off its opened task {cur}")
                proposal[i] = t = cur
            if t != -1 and self.ongoing[t].idx_next_loc > 0 and \
                    self.ongoing[t].agent_assigned != i:
                self.schedule_errors.append(f"task {t} opened by another robot")
                proposal[i] = t = -1
            if t != -1:
                seen[t] = i
        for t in self.ongoing.values():
            t.agent_assigned = -1
        for i, t in enumerate(proposal):
            self.assignment[i] = t
            if t >= 0:
                self.ongoing[t].agent_assigned = i

    def _update_tasks(self):
        for k, t in enumerate(self.assignment):
            if t == -1:
                continue
            task = self.ongoing[t]
            if self.states[k].location == task.locations[task.idx_next_loc]:
                task.idx_next_loc += 1
                if task.idx_next_loc == len(task.locations):
                    self.assignment[k] = -1
                    del self.ongoing[t]
                    self.finished += 1
                    self.new_free.append(k)
                    self.proposed[k] = -1
        self._reveal()

    # the simulator
    def _held(self, s: State) -> set[int]:
        cells = {s.location}
        if s.counter > 0 and s.current == Action.FW:
            cells.add(s.location + self.moves[s.orientation])
        return cells

    def _move(self, commands):
        for s in self.states:
            if s.delay > 0:
                s.delay -= 1
            elif self.rng.random() < self.p_delay:
                s.delay = int(self.rng.integers(1, self.max_delay + 1))
        for i, s in enumerate(self.states):
            act = Action.W
            if commands[i] == ExecutionCommand.GO and self.staged[i]:
                act = self.staged[i][0]
            if s.delay > 0:
                act = Action.W
            before = (s.location, s.orientation)
            if s.counter > 0 and s.current != Action.NA:
                if act == Action.W:
                    continue
                act = s.current
            if act == Action.W:
                continue
            if act == Action.FW:
                nxt = s.location + self.moves[s.orientation]
                r, c = divmod(nxt, self.cols)
                ok = 0 <= nxt < self.blocked.size and not self.blocked.flat[nxt] and \
                    abs(c - s.location % self.cols) + abs(r - s.location // self.cols) == 1
                assert ok, f"robot {i} moves off the free cells"
            s.counter += 1
            s.current = act
            if s.counter >= self.counter:
                s.counter, s.current = 0, Action.NA
                if act == Action.FW:
                    s.location += self.moves[s.orientation]
                else:
                    s.orientation = (s.orientation + (1 if act == Action.CR else 3)) % 4
            if (s.location, s.orientation) != before:
                self.staged[i].pop(0)
        held: dict[int, int] = {}
        for i, s in enumerate(self.states):
            for c in self._held(s):
                if c in held:
                    self.overlaps += 1
                held[c] = i
        self.timestep += 1

    def _sync(self, env, planner: bool):
        env.system_states = [_copy(s) for s in self.states]
        env.curr_states = [_copy(s) for s in (self.predicted if planner else self.states)]
        env.system_timestep = self.timestep
        env.staged_actions = [list(a) for a in self.staged]
        if planner:
            env.task_pool = {k: _task_copy(t) for k, t in self.ongoing.items()}
            env.curr_task_schedule = list(self.assignment)
            env.new_freeagents, env.new_tasks = list(self.new_free), list(self.new_tasks)
            self.new_free, self.new_tasks = [], []

    def _process_new_plan(self, executor, env):
        self._sync(env, False)
        previous = [list(a) for a in self.staged]
        planned = [[a for a in acts if a not in (Action.W, Action.NA)]
                   for acts in self.plan]
        self.predicted = executor.process_new_plan(100, Plan(self.plan), env.staged_actions)
        self.staged = [[Action(a) for a in acts] for acts in env.staged_actions]
        for i in range(self.n):
            expect = previous[i] + planned[i]
            got = self.staged[i]
            if len(got) > len(expect) or got != expect[:len(got)]:
                self.prefix_errors += 1

    def _entry(self, planner, scheduler, env):
        proposal = scheduler.plan(self.plan_ms)
        self.proposed = list(proposal)
        for i, t in enumerate(self.proposed):
            env.goal_locations[i] = [] if t == -1 else \
                [(env.task_pool[t].locations[env.task_pool[t].idx_next_loc], 0)]
        env.curr_task_schedule = list(self.proposed)
        self.plan = [list(a) for a in planner.plan(self.plan_ms)]

    def run(self, planner, scheduler, executor, ticks: int) -> "Kit":
        sys.modules["MAPF"] = mapf_module()
        env = Env(self.blocked, self.n, self.comm_ms, self.tick_ms, self.counter)
        exec_env = Env(self.blocked, self.n, self.comm_ms, self.tick_ms, self.counter)
        for part, e in ((planner, env), (scheduler, env), (executor, exec_env)):
            part.env = e
        scheduler.initialize(30000)
        planner.initialize(30000)
        executor.initialize(30000)
        self._sync(env, True)
        self._entry(planner, scheduler, env)
        while self.timestep < ticks:
            self._set_assignment(list(self.proposed))
            self._process_new_plan(executor, exec_env)
            self._sync(env, True)
            worker = threading.Thread(target=self._entry, args=(planner, scheduler, env))
            worker.start()
            remain = self.comm_ms          # the kit's count: a move's whole ticks of wall time
            while remain > 0 and self.timestep < ticks:
                t0 = time.perf_counter()
                self._sync(exec_env, False)
                commands = executor.next_command(self.tick_ms)
                self._move([ExecutionCommand(c) for c in commands])
                took = 1000.0 * (time.perf_counter() - t0)
                remain -= max(1, math.ceil(took / self.tick_ms)) * self.tick_ms
                self._update_tasks()
            worker.join()
        return self


def _task_copy(t: Task) -> Task:
    c = Task(t.task_id, t.locations, t.t_revealed)
    c.idx_next_loc, c.agent_assigned = t.idx_next_loc, t.agent_assigned
    return c
