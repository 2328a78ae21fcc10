"""Robot clearance: inflation against brute force, paths and segments kept clear."""
import math

import numpy as np
import pytest

from planner_core import Grid, PlanningError, plan
from tests.helpers.grids import free_cells, random_grid
from tests.helpers.oracle import (
    clearance_brute,
    distances,
    inflate_brute,
    segment_clearance_brute,
)


def err(fn, *a, **kw):
    with pytest.raises(PlanningError) as e:
        fn(*a, **kw)
    return e.value


# ------------------------------------------------------------------------------ clearance
@pytest.mark.parametrize("radius", [0.5, 1.0, 1.5, 2.3])
def test_inflation_matches_brute_force_and_paths_keep_clear(radius):
    rng = np.random.default_rng(int(radius * 10))
    for _ in range(6):
        blocked = random_grid(rng, 24, 28, 0.06)
        grid = Grid(blocked)
        inflated = inflate_brute(blocked, radius)
        sg = grid.search_grid(inflation_radius=radius)
        assert (sg.blocked.reshape(26, 30)[1:-1, 1:-1].astype(bool) == inflated).all()
        if (~inflated).sum() < 10:
            continue
        for start in free_cells(inflated, rng, 2):
            dist = distances(inflated, start)
            for goal in free_cells(inflated, rng, 3):
                for algo in ("astar", "jps", "adaptive_astar", "theta_star"):
                    try:
                        r = plan(grid, start, goal, algo, inflation_radius=radius)
                    except PlanningError as e:
                        assert e.code == "NO_VALID_PATH" and math.isinf(dist[goal[1], goal[0]])
                        continue
                    for x, y in r.grid_path:
                        assert clearance_brute(blocked, x + 0.5, y + 0.5) >= radius - 1e-9
                    if algo in ("astar", "jps"):
                        assert r.metrics.length == pytest.approx(dist[goal[1], goal[0]])
                    if algo in ("adaptive_astar", "theta_star"):
                        for a, b in zip(r.path, r.path[1:]):
                            # dense sampling can only over-estimate the true minimum
                            assert segment_clearance_brute(blocked, a, b) >= radius - 1e-9, \
                                (algo, a, b)


def test_start_or_goal_inside_clearance_zone():
    blocked = np.zeros((9, 9), bool)
    blocked[4, 4] = True
    g = Grid(blocked, resolution=0.1)
    e = err(plan, g, (4, 5), (0, 0), "astar", inflation_radius=1.5)
    assert e.code == "START_OCCUPIED"
    assert e.details["clearance"] == pytest.approx(0.5) and e.details["inflation_radius"] == 1.5
    e = err(plan, g, (0, 0), (5, 6), "astar", robot_radius_m=0.2)   # 2 cells
    assert e.code == "GOAL_OCCUPIED" and e.details["clearance"] == pytest.approx(math.hypot(0.5, 1.5))
    assert plan(g, (0, 0), (6, 6), "astar", robot_radius_m=0.2).goal == (6, 6)   # 2.12 away
    assert err(plan, Grid(blocked), (0, 0), (8, 8), robot_radius_m=0.2).code == "INVALID_REQUEST"
    assert plan(g, (0, 0), (8, 8), "astar", robot_radius_m=0.1).metrics.length > 0


def test_clearance_limits_and_bounded_search_grid_cache():
    from planner_core.grid import SEARCH_GRIDS_PER_MAP
    g = Grid(np.zeros((20, 20), bool), resolution=0.01)
    assert err(plan, g, (0, 0), (5, 5), "astar", inflation_radius=65).code == "INVALID_REQUEST"
    assert err(plan, g, (0, 0), (5, 5), "astar", robot_radius_m=1.0).details["option"] == "robot_radius_m"
    for k in range(10):                       # a client walking through radii
        plan(g, (0, 0), (5, 5), "astar", inflation_radius=0.1 * k)
    assert len(g._cache) <= SEARCH_GRIDS_PER_MAP


def test_start_tolerance_moves_a_start_inside_the_clearance():
    """A robot localised inside its clearance margin plans from the nearest cell the margin
    leaves free (checked against plain plans from every nearer cell, which all refuse);
    without the option, or on an obstacle itself, the start is refused."""
    blocked = np.zeros((12, 12), bool)
    blocked[5, 2:9] = True
    grid = Grid(blocked)
    opts = {"inflation_radius": 2.0}
    with pytest.raises(PlanningError) as e:
        plan(grid, (4, 4), (10, 10), "astar", **opts)
    assert e.value.code == "START_OCCUPIED"
    r = plan(grid, (4, 4), (10, 10), "astar", start_tolerance=4.0, **opts)
    assert r.requested_start == (4, 4) and r.path[0] == r.start != (4, 4)
    chosen = np.hypot(r.start[0] - 4, r.start[1] - 4)
    for y in range(12):
        for x in range(12):
            if np.hypot(x - 4, y - 4) < chosen - 1e-9:
                with pytest.raises(PlanningError) as e:
                    plan(grid, (x, y), (10, 10), "astar", **opts)
                assert e.value.code == "START_OCCUPIED"
    with pytest.raises(PlanningError) as e:
        plan(grid, (4, 5), (10, 10), "astar", start_tolerance=4.0, **opts)
    assert e.value.code == "START_OCCUPIED"
