"""One step of the lifelong planner by operations (:mod:`.epibt`): the robots' operations
carried from the step before, EPIBT's pass, then LNS on every core for the rest of the
budget, round after round from the best so far; the best joint operations' first actions
answered (or their first k, a window)."""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..clock import clock
from .epibt import DEPTH, candidates, lns, operation_paths, operation_worth, operations, \
    pibt, start
from .goal_tables import GoalTables
from .models import W

#: LNS tries per run, per robot (EPIBT's: a run is 10 tries per robot)
TRIES_PER_ROBOT = 10
#: LNS runs per round, one per core at once: each round's runs start from the best joint
#: operations so far (whatever the cores, so that a count of runs answers alike)
RUNS_PER_ROUND = 2


class OperationSteps:
    """The operation planner of one fleet on one map: ``tables`` heading-aware
    (:class:`GoalTables` with costs); ``threads``: the LNS runs at once (default: the
    cores); ``lns`` False: EPIBT's pass alone; ``depth``: actions per operation;
    ``throttle``: the share of the robots, farthest from their goals, that go last each
    step and evict no one (they move only where no other robot is in the way);
    ``follow`` False: no robot enters a cell another stands on the action before;
    ``carry``: a step starts from the last one's operations, shifted (only while the
    robots stand where its first actions led)."""

    def __init__(self, nbrs: np.ndarray, tables: GoalTables, robots: int,
                 threads: int | None = None, lns: bool = True, depth: int = DEPTH,
                 throttle: float = 0.0, follow: bool = True, carry: bool = True):
        if not 0.0 <= throttle < 1.0:
            raise ValueError(f"throttle is a share from 0 to below 1, not {throttle}")
        if tables.costs is None:
            raise ValueError("operations need heading-aware tables (a guidance's costs)")
        self.nbrs, self.tables, self.n = nbrs, tables, int(robots)
        self.lns, self.throttle = bool(lns), float(throttle)
        self.follow, self.carry = bool(follow), bool(carry)
        self.operations, self.next = operations(depth)
        self.threads = max(1, threads or min(2, os.cpu_count() or 1))
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None
        self._carried = np.zeros(self.n, np.int64)       # operations from the last step
        self._expected: tuple[np.ndarray, np.ndarray] | None = None
        self.lns_runs = 0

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
        tries = TRIES_PER_ROBOT * n
        base = (desires, used_pos, used_edge, score)

        def run(run_seed: int):
            d, up, ue, sc = (a.copy() for a in base)
            full = lns(run_seed, tries, d, cells, edges, up, ue, sd, cand, m, power, prio,
                       sc, deadline, rules) == tries
            return d, up, ue, sc, full

        done = 0
        while self.lns and clock() < deadline and (done < runs or not runs):
            batch = [seed * 1000003 + done + j for j in
                     range(min(RUNS_PER_ROUND, runs - done) if runs else RUNS_PER_ROUND)]
            results = list(self._pool.map(run, batch)) if self._pool else \
                [run(s) for s in batch]
            for result in results:                   # in seed order: deterministic
                if result[4] or not runs:            # a counted run cut short: dropped
                    done += 1
                    if result[3][0] > base[3][0]:
                        base = result[:4]            # the next round goes on from it
        self.lns_runs = done
        best = base[0]
        self._carried = self.next[best]
        return self.operations[best, :window].T.copy()

    def _start(self, pos, head, end, fixed) -> np.ndarray:
        """The operations a step starts from, conflict-free: the carried ones while the
        robots are where they led, else all waits; with robots held to an action, those
        start from it then waits, and every other robot from waits (a held move is into
        a cell no robot stands on)."""
        desires = self._carried.copy()
        if not self.carry or self._expected is None or not (
                np.array_equal(self._expected[0], pos)
                and np.array_equal(self._expected[1], head)):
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

    def expect(self, pos: np.ndarray, head: np.ndarray) -> None:
        """Where the robots stand after the answered step (the carried operations hold
        only while they are there)."""
        self._expected = (pos.copy(), head.copy())
