"""Cost layers and unknown space against a weighted Dijkstra."""
import math

import numpy as np
import pytest

from planner_core import Grid, PlanningError, plan
from tests.helpers.grids import free_cells, random_grid
from tests.helpers.oracle import check_path, distances


# ------------------------------------------------------------------------------ costs
def random_costs(rng, shape):
    return np.where(rng.random(shape) < 0.3, rng.uniform(1, 6, shape), 1.0)


@pytest.mark.parametrize("model", [dict(), dict(connectivity=4), dict(corner_cutting=True)],
                         ids=["8", "4", "8cc"])
def test_cost_layer_optimal_against_weighted_dijkstra(model):
    rng = np.random.default_rng(13)
    conn, cc = model.get("connectivity", 8), model.get("corner_cutting", False)
    for _ in range(10):
        shape = (int(rng.integers(6, 25)), int(rng.integers(6, 25)))
        blocked = random_grid(rng, *shape, 0.2)
        cost = random_costs(rng, shape)
        grid = Grid(blocked, cost=cost)
        for start in free_cells(blocked, rng, 2):
            dist = distances(blocked, start, conn, cc, cost=cost)
            for goal in free_cells(blocked, rng, 4):
                want = dist[goal[1], goal[0]]
                for algo in ("astar", "dijkstra", "bidirectional_astar"):
                    try:
                        r = plan(grid, start, goal, algo, **model)
                    except PlanningError as e:
                        assert e.code == "NO_VALID_PATH" and math.isinf(want)
                        continue
                    got = check_path(blocked, r.grid_path, start, goal, conn, cc, cost=cost)
                    assert got == pytest.approx(want, rel=1e-9), (algo, start, goal)


def test_path_avoids_expensive_band():
    blocked = np.zeros((7, 9), bool)
    cost = np.ones((7, 9))
    cost[0:6, 4] = 50.0                                      # expensive wall with a free gap at y=6
    r = plan(Grid(blocked, cost=cost), (0, 0), (8, 0), "astar")
    assert (4, 6) in r.grid_path
    assert plan(Grid(blocked), (0, 0), (8, 0), "astar").metrics.length == 8


# ------------------------------------------------------------------------------ unknown
def test_allow_unknown_with_cost_against_oracle():
    rng = np.random.default_rng(17)
    for _ in range(8):
        blocked = random_grid(rng, 15, 15, 0.15)
        unknown = random_grid(rng, 15, 15, 0.25) & ~blocked
        grid = Grid(blocked, unknown=unknown)
        cost = np.where(unknown, 3.0, 1.0)
        for start in free_cells(blocked | unknown, rng, 2):
            d_blocked = distances(blocked | unknown, start)
            d_allowed = distances(blocked, start, cost=cost)
            for goal in free_cells(blocked | unknown, rng, 3):
                for allow, dist in ((False, d_blocked), (True, d_allowed)):
                    want = dist[goal[1], goal[0]]
                    try:
                        r = plan(grid, start, goal, "astar", allow_unknown=allow, unknown_cost=3.0)
                    except PlanningError as e:
                        assert e.code == "NO_VALID_PATH" and math.isinf(want)
                        continue
                    c = cost if allow else None
                    got = check_path(blocked if allow else blocked | unknown, r.grid_path,
                                     start, goal, cost=c)
                    assert got == pytest.approx(want)


@pytest.mark.parametrize("value", [1e300, 1e304, 1e306, 1e307, 1e308])
def test_bidirectional_matches_astar_at_extreme_costs(value):
    """Strips of cells costing up to 1e308 (a crossing can sum past the largest float):
    where the weighted Dijkstra's cost is finite, bidirectional A* and A* both equal it;
    where it overflows to infinity, both still find a path, as A* and Dijkstra do."""
    rng = np.random.default_rng(int(math.log10(value)))
    for _ in range(12):
        h, w = int(rng.integers(6, 14)), int(rng.integers(8, 16))
        blocked = random_grid(rng, h, w, 0.1)
        cost = np.ones((h, w))
        x0 = int(rng.integers(2, w - 4))
        cost[:, x0:x0 + int(rng.integers(1, 4))] = value
        grid = Grid(blocked, cost=cost)
        for start in free_cells(blocked, rng, 2):
            dist = distances(blocked, start, cost=cost)
            for goal in free_cells(blocked, rng, 3):
                got = {}
                for algo in ("astar", "dijkstra", "bidirectional_astar"):
                    try:
                        got[algo] = plan(grid, start, goal, algo).grid_path
                    except PlanningError as e:
                        assert e.code == "NO_VALID_PATH"
                        got[algo] = None
                reached = {a: p is not None for a, p in got.items()}
                assert len(set(reached.values())) == 1, (reached, start, goal, value)
                want = dist[goal[1], goal[0]]
                if math.isfinite(want):
                    for algo, p in got.items():
                        c = check_path(blocked, p, start, goal, cost=cost)
                        assert c == pytest.approx(want, rel=1e-9), (algo, start, goal)
