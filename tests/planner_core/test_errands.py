"""Our errand assigner: the least total true distance (against every permutation), overdue
errands first, unreachable pairs left out."""
import itertools

import numpy as np

from planner_core import Grid
from planner_core.fleet.errands import assign_nearest
from planner_core.fleet.goal_tables import GoalTables
from planner_core.fleet.graph import fleet_grid
from tests.helpers.grids import random_grid


def _bfs(fg, a, b):
    """Steps from vertex a to b by a plain breadth-first search (None: unreachable)."""
    seen, frontier, d = {a}, [a], 0
    while frontier:
        if b in frontier:
            return d
        nxt = []
        for v in frontier:
            for u in fg.nbrs[v]:
                if u >= 0 and u not in seen:
                    seen.add(int(u))
                    nxt.append(int(u))
        frontier, d = nxt, d + 1
    return None


def test_the_assignment_is_the_cheapest_one():
    rng = np.random.default_rng(3)
    for _ in range(20):
        fg = fleet_grid(Grid(random_grid(rng, 9, 11, 0.2)))
        robots = rng.choice(fg.size, 4, replace=False)
        errands = rng.choice(fg.size, 5, replace=False)
        tables = GoalTables(fg.nbrs, 4)
        pairs = assign_nearest(tables, robots, errands)
        cost = {(r, e): _bfs(fg, int(robots[r]), int(errands[e]))
                for r in range(4) for e in range(5)}
        best = min(
            (sum(cost[r, e] for r, e in enumerate(p) if cost[r, e] is not None),
             -sum(cost[r, e] is not None for r, e in enumerate(p)))
            for p in itertools.permutations(range(5), 4))
        got = sum(cost[r, e] for r, e in pairs)
        assert all(cost[r, e] is not None for r, e in pairs)
        assert len({e for _, e in pairs}) == len(pairs)
        if -best[1] == len(pairs):           # as many pairs as the best can make
            assert got == best[0]


def test_overdue_errands_go_first_the_oldest_first():
    fg = fleet_grid(Grid(np.zeros((1, 10), bool)))
    tables = GoalTables(fg.nbrs, 1)
    robot = np.array([0])
    assert assign_nearest(tables, robot, np.array([1, 9])) == [(0, 0)]
    assert assign_nearest(tables, robot, np.array([1, 9]), waited=np.array([5, 100]),
                          max_wait=100) == [(0, 1)]          # the far one: overdue
    assert assign_nearest(tables, robot, np.array([1, 8, 9]),
                          waited=np.array([0, 150, 300]), max_wait=100) == [(0, 2)]


def test_unreachable_errands_are_left_out():
    blocked = np.zeros((3, 5), bool)
    blocked[:, 2] = True                     # two halves
    fg = fleet_grid(Grid(blocked))
    tables = GoalTables(fg.nbrs, 1)
    right = fg.vertex_of(4, 1)
    assert assign_nearest(tables, np.array([fg.vertex_of(0, 0)]), np.array([right])) == []


def test_one_robot_at_a_time_is_bound_for_a_cell():
    """Of errands at one cell only the first is matched, and errands at a cell a busy
    robot is bound for wait: two free robots beside cell 5 do not both go there."""
    fg = fleet_grid(Grid(np.zeros((1, 10), bool)))
    tables = GoalTables(fg.nbrs, 2)
    robots = np.array([4, 6])
    assert sorted(assign_nearest(tables, robots, np.array([5, 5, 9]))) == [(0, 0), (1, 2)]
    assert assign_nearest(tables, robots, np.array([5, 9]), busy=np.array([5])) == [(1, 1)]
    assert assign_nearest(tables, robots, np.array([5]), busy=np.array([5])) == []
