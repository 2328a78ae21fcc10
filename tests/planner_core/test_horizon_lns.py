"""LNS over the robots' paths across a horizon (:mod:`planner_core.fleet.horizon_lns`): its
space-time A* against scipy's Dijkstra over the time-expanded states, the joint paths it
keeps against an independent conflict check, and the technique's effect on errands
(fails without it)."""
import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from planner_core import Grid
from planner_core.fleet import guidance, horizon_lns
from planner_core.fleet.goal_tables import GoalTables
from planner_core.fleet.graph import fleet_grid
from planner_core.fleet.lifelong import SPARSE, LifelongPlanner
from planner_core.fleet.models import C, F, R, W
from tests.helpers.grids import random_grid
from tests.planner_core.test_operations import instance, run, sim_of

HZ = 5


def walk(nbrs, v, h, actions):
    """The states ``(v, h)`` after each action (F into no cell stays: the test's own)."""
    out = []
    for a in actions:
        if a == F and nbrs[v, h] >= 0:
            v = int(nbrs[v, h])
        elif a == R:
            h = (h + 1) % 4
        elif a == C:
            h = (h + 3) % 4
        out.append((v, h))
    return out


def oracle(fg, costs, table, start, goal, others, follow, first):
    """The cheapest cost of HZ actions from ``start`` by scipy's Dijkstra over the states
    ``(t, v, h, reached)`` and a sink: an action costs ``costs[v, h]`` (F) or 1 until the
    goal is reached, 0 after; a path that never reaches it pays the table from where it
    ends. ``others``: the other robots' cells per time (0: now), which the robot may not
    share, swap with, nor (without ``follow``) enter a time after, or leave into.
    ``first``: the only first action, or -1."""
    nv = fg.size
    idx = lambda t, v, h, d: ((t * nv + v) * 4 + h) * 2 + d     # noqa: E731
    sink = (HZ + 1) * nv * 8
    rows, cols, w = [], [], []
    for t in range(HZ):
        here = {o[t] for o in others}
        there = {o[t + 1] for o in others}
        swaps = {(o[t + 1], o[t]) for o in others}
        for v in range(nv):
            for h in range(4):
                for d in (0, 1):
                    for a in (F, R, C, W):
                        if t == 0 and first >= 0 and a != first:
                            continue
                        u, h2 = v, h
                        if a == F:
                            u = int(fg.nbrs[v, h])
                            if u < 0:
                                continue
                        elif a == R:
                            h2 = (h + 1) % 4
                        elif a == C:
                            h2 = (h + 3) % 4
                        if u in there or (u != v and (v, u) in swaps):
                            continue
                        if not follow and u != v and (u in here or v in there):
                            continue
                        c = 0 if d else (float(costs[v, h]) if a == F else 1.0)
                        rows.append(idx(t, v, h, d))
                        cols.append(idx(t + 1, u, h2, int(d or u == goal)))
                        w.append(c + 1e-9)        # scipy drops explicit zeros
    for v in range(nv):
        for h in range(4):
            for d in (0, 1):
                left = 0.0 if d else table[4 * v + h]
                if np.isfinite(left):
                    rows.append(idx(HZ, v, h, d)), cols.append(sink), w.append(left + 1e-9)
    g = csr_matrix((w, (rows, cols)), shape=(sink + 1, sink + 1))
    v0, h0 = start
    got = dijkstra(g, indices=idx(0, v0, h0, int(v0 == goal)))[sink]
    return round(got) if np.isfinite(got) else -1


@pytest.mark.parametrize("seed", range(12))
def test_space_time_astar_finds_scipys_cheapest_path(seed):
    rng = np.random.default_rng(seed)
    fg = fleet_grid(Grid(random_grid(rng, 6, 7, 0.2)))
    if fg.size < 8:
        pytest.skip("too few free cells")
    costs = guidance.build(["none", "rows"][seed % 2], fg.cells, fg.width)
    tables = GoalTables(fg.nbrs, 1, costs=costs)
    cells = rng.choice(fg.size, 5, replace=False)
    pos = cells[:4].astype(np.int64)
    head = rng.integers(0, 4, 4).astype(np.int64)
    goal = np.full(4, -1, np.int64)
    goal[0] = cells[4]
    slot = np.full(4, -1, np.int64)
    slot[0] = tables.slots(goal[:1])[0]
    act = rng.integers(0, 4, (4, HZ)).astype(np.int64)
    act[0] = W
    for r in range(1, 4):                     # the others' moves into no cell: waits
        for t, (v, h) in enumerate([(pos[r], head[r])] + walk(fg.nbrs, pos[r], head[r],
                                                                act[r])[:-1]):
            if act[r, t] == F and fg.nbrs[v, h] < 0:
                act[r, t] = W
    cell, edge = np.empty_like(act), np.empty_like(act)
    horizon_lns.trace(fg.nbrs, costs, pos, head, act, goal, slot, tables.slab,
                      tables.unreachable, cell, edge)
    used_pos, used_edge = horizon_lns.occupancy(cell[1:], edge[1:], fg.size)
    used_pos[used_pos >= 0] += 1              # the others are robots 1-3
    used_edge[used_edge >= 0] += 1
    others = [[int(pos[r])] + [v for v, _ in walk(fg.nbrs, pos[r], head[r], act[r])]
              for r in range(1, 4)]
    table = tables.slab[slot[0]].astype(float)
    table[tables.slab[slot[0]] == tables.unreachable] = np.inf
    occ_now = np.full(fg.size, -1, np.int64)
    occ_now[pos] = np.arange(4)
    ws = horizon_lns.workspace(fg.size, HZ)
    for follow in (True, False):
        for first in (-1, int(rng.integers(0, 4))):
            fixed = np.full(4, -1, np.int64)
            fixed[0] = first
            path = np.empty(HZ, np.int64)
            got = horizon_lns.astar(0, fg.nbrs, costs, pos, head, goal, slot, tables.slab,
                                    tables.unreachable, used_pos, used_edge, occ_now,
                                    follow, fixed, ws, path, 0.0)
            want = oracle(fg, costs, table, (int(pos[0]), int(head[0])), int(goal[0]),
                          others, follow, first)
            assert got == want, (follow, first, got, want)
            if got >= 0:                      # the path it gives costs what it says
                mine = np.array([path])
                k = horizon_lns.trace(fg.nbrs, costs, pos[:1], head[:1], mine, goal[:1],
                                      slot[:1], tables.slab, tables.unreachable,
                                      np.empty_like(mine), np.empty_like(mine))
                assert k[0] == got
                assert first < 0 or path[0] == first


def conflicts(fg, pos, head, act, follow):
    """Pairs of robots that share a cell, swap, or (without ``follow``) enter a cell
    another stood on the action before: the test's own walk of every path."""
    n = len(pos)
    at = [[int(pos[r])] + [v for v, _ in walk(fg.nbrs, pos[r], head[r], act[r])]
          for r in range(n)]
    bad = []
    for t in range(act.shape[1]):
        for a in range(n):
            for b in range(n):
                if a == b:
                    continue
                if a < b and at[a][t + 1] == at[b][t + 1]:
                    bad.append(("cell", t, a, b))
                if a < b and at[a][t] == at[b][t + 1] and at[b][t] == at[a][t + 1] \
                        and at[a][t] != at[a][t + 1]:
                    bad.append(("swap", t, a, b))
                if not follow and at[a][t + 1] != at[a][t] and at[a][t + 1] == at[b][t]:
                    bad.append(("follow", t, a, b))
    return bad


@pytest.mark.parametrize("follow", [True, False])
@pytest.mark.parametrize("seed", range(4))
def test_lns_keeps_paths_conflict_free_and_never_costlier(seed, follow):
    rng = np.random.default_rng(seed)
    fg = fleet_grid(Grid(random_grid(rng, 10, 10, 0.15)))
    n, hz = 14, 8
    costs = guidance.build("rows", fg.cells, fg.width)
    tables = GoalTables(fg.nbrs, n, costs=costs)
    cells = rng.choice(fg.size, n, replace=False).astype(np.int64)
    head = rng.integers(0, 4, n).astype(np.int64)
    goal = rng.choice(fg.size, n).astype(np.int64)
    slot = tables.slots(goal)
    act = np.full((n, hz), W, np.int64)                # all waits: conflict-free
    cell, edge = np.empty_like(act), np.empty_like(act)
    cost = horizon_lns.trace(fg.nbrs, costs, cells, head, act, goal, slot, tables.slab,
                             tables.unreachable, cell, edge)
    before = cost.sum()
    used_pos, used_edge = horizon_lns.occupancy(cell, edge, fg.size)
    occ_now = np.full(fg.size, -1, np.int64)
    occ_now[cells] = np.arange(n)
    here = tables.slab[slot, cells * 4 + head].astype(np.int64)
    fixed = np.full(n, -1, np.int64)
    made = horizon_lns.improve(seed, 60, fg.nbrs, costs, cells, head, goal, slot,
                               tables.slab, tables.unreachable, act, cell, edge, cost,
                               used_pos, used_edge, occ_now, follow, fixed, cost - here,
                               horizon_lns.workspace(fg.size, hz), 0.0)
    assert made == 60
    assert conflicts(fg, cells, head, act, follow) == []
    again = horizon_lns.trace(fg.nbrs, costs, cells, head, act, goal, slot, tables.slab,
                              tables.unreachable, np.empty_like(act), np.empty_like(act))
    assert (again == cost).all()                       # the costs it keeps are the paths'
    assert cost.sum() < before                         # robots with goals did not all wait
    assert (cost >= here).all()                        # none beats its own table


def planner(blocked, n, horizon, threads=2):
    return LifelongPlanner(Grid(blocked), n, "rotation", seed=0, operations=True,
                           guidance="none", rollouts=2, threads=threads, horizon=horizon)


def test_lns_over_paths_finishes_more_errands_than_the_operations_own():
    """The technique on and off: the same sparse instances, seed and LNS run counts."""
    done = {}
    for horizon in (0, 12):
        done[horizon] = 0
        for seed in range(3):
            blocked, starts, tasks = instance(seed, 14, 18, 24)
            sim = run(sim_of(blocked, starts, tasks), planner(blocked, 24, horizon), 150,
                      18)
            assert sim.all_valid
            done[horizon] += sim.finished
    assert done[12] >= 1.05 * done[0], done


def test_lns_over_paths_answers_alike_on_any_machine():
    blocked, starts, tasks = instance(4, 12, 12, 20)
    answers = []
    for threads in (1, 2):
        sim = run(sim_of(blocked, starts, tasks), planner(blocked, 20, 12, threads), 40, 12)
        answers.append((sim.finished, sim.loc.tolist(), sim.head.tolist()))
    assert answers[0] == answers[1]


def test_dense_fleets_keep_the_operations_own_lns_and_rows():
    blocked, _, _ = instance(5, 10, 10, 1)
    free = int((~blocked).sum())
    sparse = LifelongPlanner(Grid(blocked), int(SPARSE * free), "rotation",
                             operations=True, guidance="auto", horizon=12)
    dense = LifelongPlanner(Grid(blocked), int(SPARSE * free) + 1, "rotation",
                            operations=True, guidance="auto", horizon=12)
    assert (sparse.ops.horizon, sparse.guidance) == (12, "none")
    assert (dense.ops.horizon, dense.guidance) == (0, "rows")
    with pytest.raises(ValueError, match="horizon"):
        LifelongPlanner(Grid(blocked), 3, "rotation", operations=True, depth=6, horizon=4)
