"""One step of the lifelong planner by operations (:mod:`.epibt`): the robots' operations
carried from the step before, EPIBT's pass, then LNS on every core for the rest of the
budget, round after round from the best so far; the best joint operations' first actions
answered (or their first k, a window). With a ``horizon``, the budget after the pass goes
to LNS over paths across the horizon instead (:mod:`.horizon_lns`), started from the
better of the pass's operations (then waits) and the last step's paths, shifted."""
from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..clock import clock
from .epibt import DEPTH, candidates, lns, operation_paths, operation_worth, operations, \
    pibt, start
from .goal_tables import GoalTables, cores
from .horizon_lns import improve, occupancy, trace, workspace
from .models import W

#: LNS tries per run, per robot (EPIBT's: a run is 10 tries per robot)
TRIES_PER_ROBOT = 10
#: LNS runs per round, one per core at once: each round's runs start from the best joint
#: operations so far (whatever the cores, so that a count of runs answers alike)
RUNS_PER_ROUND = 2
#: LNS iterations over the horizon per run, per robot
HORIZON_ITERATIONS_PER_ROBOT = 1


class OperationSteps:
    """The operation planner of one fleet on one map: ``tables`` heading-aware
    (:class:`GoalTables` with costs); ``threads``: the LNS runs at once (default: the
    cores); ``lns`` False: EPIBT's pass alone; ``depth``: actions per operation;
    ``throttle``: the share of the robots, farthest from their goals, that go last each
    step and evict no one (they move only where no other robot is in the way);
    ``follow`` False: no robot enters a cell another stands on the action before;
    ``carry``: a step starts from the last one's operations, shifted (only while the
    robots stand where its first actions led); ``horizon`` (0: none, else at least
    ``depth``): the actions ahead that the LNS over paths plans (:mod:`.horizon_lns`)."""

    def __init__(self, nbrs: np.ndarray, tables: GoalTables, robots: int,
                 threads: int | None = None, lns: bool = True, depth: int = DEPTH,
                 throttle: float = 0.0, follow: bool = True, carry: bool = True,
                 horizon: int = 0):
        if not 0.0 <= throttle < 1.0:
            raise ValueError(f"throttle is a share from 0 to below 1, not {throttle}")
        if horizon and horizon < depth:
            raise ValueError(f"a horizon is at least the depth ({depth}), not {horizon}")
        if tables.costs is None:
            raise ValueError("operations need heading-aware tables (a guidance's costs)")
        self.nbrs, self.tables, self.n = nbrs, tables, int(robots)
        self.lns, self.throttle = bool(lns), float(throttle)
        self.follow, self.carry = bool(follow), bool(carry)
        self.operations, self.next = operations(depth)
        self.threads = cores(threads)
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None
        self._carried = np.zeros(self.n, np.int64)       # operations from the last step
        self._expected: tuple[np.ndarray, np.ndarray] | None = None
        self.lns_runs = 0
        #: the seconds the last step took before its LNS (the operations, their worth and
        #: EPIBT's pass), which the next step's tables leave time for (None: no step yet)
        self.pass_s: float | None = None
        self.horizon = int(horizon) if lns else 0
        self._paths = np.full((self.n, self.horizon), W, np.int64)   # carried, shifted
        self._spaces = [workspace(len(nbrs), self.horizon) for _ in range(RUNS_PER_ROUND)] \
            if self.horizon else []

    def step(self, pos: np.ndarray, head: np.ndarray, goal: np.ndarray, slot: np.ndarray,
             deadline: float, seed: int, runs: int = 0, fixed: np.ndarray | None = None,
             window: int = 1) -> np.ndarray:
        """``(window, robots)`` joint actions for robots at vertices ``pos`` with
        ``head``ings going to vertices ``goal`` (tables ``slot``; -1: none), by
        ``deadline`` (the clock's seconds). ``runs`` > 0: exactly that many LNS runs (the
        answer then depends on ``seed`` alone, while they end by the deadline), else as
        many as the deadline allows.
        ``fixed[r]`` >= 0: the first action robot r makes whatever is answered."""
        t, n = self.tables, self.n
        began = time.perf_counter()
        fixed = np.full(n, -1, np.int64) if fixed is None else fixed
        cells, edges, end = operation_paths(self.nbrs, pos, head, self.operations)
        sd = operation_worth(cells, end, goal, slot, t.slab, t.unreachable)
        cand, m = candidates(sd, self.operations, fixed)
        desires = self._start(pos, head, end, fixed)
        here = np.where(slot >= 0, t.slab[np.maximum(slot, 0), pos * 4 + head], 0)
        prio = np.where(slot >= 0, here.astype(np.float64), np.inf)
        order = np.argsort(prio, kind="stable")
        rank = np.empty(n, np.float64)
        rank[order] = np.arange(n)
        power = ((n + 1 - rank) / (n + 1)) ** 2
        if self.throttle:
            held = rank >= (1.0 - self.throttle) * np.count_nonzero(slot >= 0)
            prio[held], power[held] = np.inf, 0.0
        occ_now = np.full(len(self.nbrs), -1, np.int64)
        occ_now[pos] = np.arange(n)
        rules = (occ_now, pos, self.follow)
        used_pos, used_edge, score = start(desires, cells, edges, sd, power, len(self.nbrs))
        pibt(order, desires, cells, edges, used_pos, used_edge, sd, cand, m, power, prio,
             score, deadline, rules)
        self.pass_s = time.perf_counter() - began
        if self.horizon:
            act = self._horizon(pos, head, goal, slot, desires, fixed, rules, here,
                                deadline, seed, runs)
            self._paths = np.concatenate([act[:, 1:], np.full((n, 1), W, np.int64)], 1)
            return act[:, :window].T.copy()
        tries = TRIES_PER_ROBOT * n

        def run(base, run_seed, _):
            d, up, ue, sc = (a.copy() for a in base)
            full = lns(run_seed, tries, d, cells, edges, up, ue, sd, cand, m, power, prio,
                       sc, deadline, rules) == tries
            return (d, up, ue, sc), full

        best = (desires, used_pos, used_edge, score)
        if self.lns:
            best = self._rounds(run, best, lambda a, b: a[3][0] > b[3][0], deadline, seed,
                                runs)
        self._carried = self.next[best[0]]
        return self.operations[best[0], :window].T.copy()

    def _horizon(self, pos, head, goal, slot, best, fixed, rules, here, deadline, seed,
                 runs) -> np.ndarray:
        """The joint paths over the horizon, ``(robots, horizon)`` actions: the better of
        the operations ``best`` (then waits) and the carried paths, improved by LNS runs
        on every core until ``deadline`` (or exactly ``runs`` runs), two at a time from
        the best so far; ``here``: each robot's table cost now."""
        t, n, hz = self.tables, self.n, self.horizon
        costs, slab, far = t.costs, t.slab, t.unreachable
        act = np.full((n, hz), W, np.int64)
        act[:, :self.operations.shape[1]] = self.operations[best]
        cell, edge = np.empty((n, hz), np.int64), np.empty((n, hz), np.int64)
        cost = trace(self.nbrs, costs, pos, head, act, goal, slot, slab, far, cell, edge)
        if self._on_carried(pos, head) and (fixed < 0).all():
            c2, e2 = np.empty_like(cell), np.empty_like(edge)
            k2 = trace(self.nbrs, costs, pos, head, self._paths, goal, slot, slab, far, c2,
                       e2)
            if k2.sum() < cost.sum():
                act, cell, edge, cost = self._paths.copy(), c2, e2, k2
        late = cost - here.astype(np.int64)
        used_pos, used_edge = occupancy(cell, edge, len(self.nbrs))
        occ_now, _, follow = rules
        iterations = HORIZON_ITERATIONS_PER_ROBOT * n

        def run(base, run_seed, j):
            a, c, e, k, up, ue = (x.copy() for x in base)
            made = improve(run_seed, iterations, self.nbrs, costs, pos, head, goal, slot,
                           slab, far, a, c, e, k, up, ue, occ_now, follow, fixed, late,
                           self._spaces[j], deadline)
            return (a, c, e, k, up, ue), made == iterations

        best = self._rounds(run, (act, cell, edge, cost, used_pos, used_edge),
                            lambda a, b: a[3].sum() < b[3].sum(), deadline, seed, runs)
        return best[0]

    def _rounds(self, run, best, better, deadline: float, seed: int, runs: int):
        """LNS rounds until ``deadline`` (or exactly ``runs`` runs): each round makes
        :data:`RUNS_PER_ROUND` runs at once, ``run(best, run_seed, j) -> (result, full)``
        for its ``j``-th, all from the best so far, and keeps a result that is
        ``better(result, best)``, in seed order (so a count of runs answers alike
        whatever the cores). A counted run cut short by the deadline is dropped."""
        done = 0
        while clock() < deadline and (done < runs or not runs):
            count = min(RUNS_PER_ROUND, runs - done) if runs else RUNS_PER_ROUND
            jobs = [(best, seed * 1000003 + done + j, j) for j in range(count)]
            results = list(self._pool.map(run, *zip(*jobs))) if self._pool and count > 1 \
                else [run(*job) for job in jobs]
            for result, full in results:
                if full or not runs:
                    done += 1
                    if better(result, best):
                        best = result
        self.lns_runs = done
        return best

    def _on_carried(self, pos, head) -> bool:
        """Whether the robots stand where the last step's first actions led."""
        return self.carry and self._expected is not None and \
            np.array_equal(self._expected[0], pos) and \
            np.array_equal(self._expected[1], head)

    def _start(self, pos, head, end, fixed) -> np.ndarray:
        """The operations a step starts from, conflict-free: the carried ones while the
        robots are where they led, else all waits; with robots held to an action, those
        start from it then waits, and every other robot from waits (a held move is into
        a cell no robot stands on)."""
        desires = self._carried.copy()
        if not self._on_carried(pos, head):
            desires[:] = 0
        desires[end[np.arange(self.n), desires] < 0] = 0
        held = fixed >= 0
        if held.any():
            ops = self.operations
            alone = np.flatnonzero((ops[:, 1:] == W).all(axis=1))      # one action, waits
            first = np.zeros(4, np.int64)
            first[ops[alone, 0]] = alone
            desires[:] = 0
            desires[held] = first[fixed[held]]
        return desires

    def forget(self) -> None:
        """The answered step was not the planned one: the next starts from all waits."""
        self._carried[:] = 0
        self._paths[:] = W

    def expect(self, pos: np.ndarray, head: np.ndarray) -> None:
        """Where the robots stand after the answered step (the carried operations hold
        only while they are there)."""
        self._expected = (pos.copy(), head.copy())
