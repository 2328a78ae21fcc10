"""JPS, Theta*, robot clearance, cost layers, unknown space and goal tolerance, each
against an independent reference (oracle.py)."""
import base64
import io
import math

import numpy as np
import pytest
from PIL import Image

from conftest import read_scen
from gridutil import free_cells, random_grid
from oracle import (check_path, clearance_brute, distances, inflate_brute, segment_clear,
                    segment_clearance_brute)
from planner_core import Grid, PlanningError, plan
from planner_core.formats import load_map_file
from planner_core.formats.json_maps import grid_from_input


def err(fn, *a, **kw):
    with pytest.raises(PlanningError) as e:
        fn(*a, **kw)
    return e.value


# ------------------------------------------------------------------------------ JPS
def test_jps_optimal_on_random_grids():
    rng = np.random.default_rng(21)
    checked = 0
    for _ in range(40):
        blocked = random_grid(rng, int(rng.integers(5, 40)), int(rng.integers(5, 40)),
                            float(rng.uniform(0.05, 0.45)))
        grid = Grid(blocked)
        for start in free_cells(blocked, rng, 3):
            dist = distances(blocked, start)
            for goal in free_cells(blocked, rng, 5):
                want = dist[goal[1], goal[0]]
                try:
                    r = plan(grid, start, goal, "jps")
                except PlanningError as e:
                    assert e.code == "NO_VALID_PATH" and math.isinf(want), (start, goal)
                    continue
                got = check_path(blocked, r.grid_path, start, goal)
                assert got == pytest.approx(want, abs=1e-9), (start, goal)
                assert r.metrics.length == pytest.approx(got)
                checked += 1
    assert checked > 300


def test_jps_scenario_published_lengths(movingai_dir):
    grid = load_map_file(movingai_dir / "random-32-32-10.map")
    for start, goal, optimal in read_scen(movingai_dir / "random-32-32-10-random-1.scen"):
        r = plan(grid, start, goal, "jps")
        assert check_path(grid.blocked, r.grid_path, start, goal) == pytest.approx(optimal, abs=1e-4)


@pytest.mark.parametrize("name", ["den520d", "brc202d", "Berlin_1_256", "maze-128-128-1",
                                  "warehouse-10-20-10-2-1"])
def test_jps_optimal_on_movingai(movingai_dir, name):
    grid = load_map_file(movingai_dir / f"{name}.map")
    rng = np.random.default_rng(4)
    for start in free_cells(grid.blocked, rng, 2):
        dist = distances(grid.blocked, start)
        reach = np.argwhere(np.isfinite(dist))
        for i in rng.choice(len(reach), size=6):
            gy, gx = (int(v) for v in reach[i])
            r = plan(grid, start, (gx, gy), "jps")
            assert check_path(grid.blocked, r.grid_path, start, (gx, gy)) == pytest.approx(
                dist[gy, gx], abs=1e-6)


def test_jps_refuses_what_it_cannot_honour():
    g = Grid(np.zeros((4, 4), bool))
    assert err(plan, g, (0, 0), (3, 3), "jps", connectivity=4).details["option"] == "connectivity"
    assert err(plan, g, (0, 0), (3, 3), "jps", corner_cutting=True).code == "INVALID_REQUEST"
    gc = Grid(np.zeros((4, 4), bool), cost=np.full((4, 4), 2.0))
    assert err(plan, gc, (0, 0), (3, 3), "jps").details["option"] == "uniform_cost"
    assert err(plan, g, (0, 0), (3, 3), "jps", heuristic="manhattan").code == "INVALID_REQUEST"


# ------------------------------------------------------------------------------ Theta*
@pytest.mark.parametrize("model", [dict(), dict(corner_cutting=True), dict(connectivity=4)],
                         ids=["8", "8cc", "4"])
def test_theta_star_segments_clear_and_never_longer_than_grid_optimal(model):
    rng = np.random.default_rng(8)
    conn, cc = model.get("connectivity", 8), model.get("corner_cutting", False)
    shorter = 0
    for _ in range(25):
        blocked = random_grid(rng, int(rng.integers(6, 30)), int(rng.integers(6, 30)),
                            float(rng.uniform(0.1, 0.35)))
        grid = Grid(blocked)
        for start in free_cells(blocked, rng, 2):
            dist = distances(blocked, start, conn, cc)
            for goal in free_cells(blocked, rng, 4):
                want = dist[goal[1], goal[0]]
                try:
                    r = plan(grid, start, goal, "theta_star", **model)
                except PlanningError as e:
                    assert e.code == "NO_VALID_PATH" and math.isinf(want)
                    continue
                assert r.path[0] == start and r.path[-1] == goal
                for a, b in zip(r.path, r.path[1:]):
                    assert segment_clear(blocked, a, b, cc), (a, b)
                assert r.metrics.length <= want + 1e-9
                shorter += r.metrics.length < want - 1e-9
    assert shorter > 20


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


def test_cost_layer_inputs():
    og = grid_from_input({"format": "occupancy_grid", "width": 3, "height": 1,
                          "data": [0, 50, 100]})
    assert og.blocked.tolist() == [[False, False, True]]
    assert og.cost.tolist() == [[1.0, 2.0, 1.0]]           # 1 + 2 * 50 / 100
    assert grid_from_input({"format": "occupancy_grid", "width": 2, "height": 1,
                            "data": [0, 50], "cost_scale": 0}).cost is None
    arr = np.array([[255, 128, 0]], np.uint8)
    buf = io.BytesIO()
    Image.fromarray(arr, "L").save(buf, format="PNG")
    data = base64.b64encode(buf.getvalue()).decode()
    scale = grid_from_input({"format": "png_base64", "data": data, "mode": "scale"})
    assert scale.blocked.tolist() == [[False, False, True]] and scale.unknown is None
    assert scale.cost[0, 1] == pytest.approx(1 + 2 * (1 - 128 / 255))
    tri = grid_from_input({"format": "png_base64", "data": data})
    assert tri.cost is None and tri.unknown.tolist() == [[False, True, False]]
    cells = grid_from_input({"format": "cells", "cells": [[0, 0]], "costs": [[1, 3.5]]})
    assert cells.cost.tolist() == [[1.0, 3.5]]
    for bad in ([[1]], [[0.5, 1]], [[1, "x"]]):
        assert err(grid_from_input, {"format": "cells", "cells": [[0, 0]], "costs": bad}).code == "INVALID_MAP"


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


# ------------------------------------------------------------------------------ goal tolerance
def test_goal_tolerance_picks_nearest_reachable_free_cell():
    blocked = np.zeros((10, 10), bool)
    blocked[4:7, 4:7] = True                 # goal (5, 5) inside a 3x3 block
    blocked[0:10, 8] = True                  # a wall: x = 9 is unreachable from x < 8
    g = Grid(blocked)
    r = plan(g, (0, 0), (5, 5), "astar", goal_tolerance=2)
    assert r.requested_goal == (5, 5)
    # the nearest free cells are 2 away: (5, 3), (3, 5), (7, 5), (5, 7); ties: smallest y, x
    assert r.goal == (5, 3) and r.path[-1] == (5, 3)
    dist = distances(blocked, (0, 0))
    assert r.metrics.length == pytest.approx(dist[3, 5])
    assert err(plan, g, (0, 0), (5, 5), "astar", goal_tolerance=1).code == "GOAL_OCCUPIED"
    # unreachable free goal: the nearest reachable cell on this side of the wall
    r = plan(g, (0, 0), (9, 5), "astar", goal_tolerance=2.5)
    assert r.goal == (7, 5)
    assert err(plan, g, (0, 0), (9, 5), "astar", goal_tolerance=1).code == "NO_VALID_PATH"
    # a free, reachable goal is kept as it is
    assert plan(g, (0, 0), (2, 2), "astar", goal_tolerance=3).requested_goal is None


# ------------------------------------------------------------------------------ cost matrix
def test_cost_matrix_against_oracle():
    from planner_core.cost_matrix import cost_matrix
    rng = np.random.default_rng(23)
    blocked = random_grid(rng, 30, 40, 0.25)
    cost = random_costs(rng, blocked.shape)
    for grid, c in ((Grid(blocked), None), (Grid(blocked, cost=cost), cost)):
        sources = free_cells(blocked, rng, 5)
        targets = free_cells(blocked, rng, 7) + [sources[0]]
        m = cost_matrix(grid, sources, targets)
        for i, s in enumerate(sources):
            dist = distances(blocked, s, cost=c)
            for j, t in enumerate(targets):
                want = dist[t[1], t[0]]
                assert (m.costs[i][j] is None) == math.isinf(want)
                if m.costs[i][j] is not None:
                    assert m.costs[i][j] == pytest.approx(want)
    e = err(cost_matrix, Grid(blocked), [(0, 0), (99, 0)], [(1, 1)])
    assert e.code == "START_OUTSIDE_MAP" and e.details["index"] == 1
    assert err(cost_matrix, Grid(blocked), [(0, 0)], [(1, 1)], heuristic="octile").code == "INVALID_REQUEST"


def test_clearance_limits_and_bounded_search_grid_cache():
    from planner_core.grid import SEARCH_GRIDS_PER_MAP
    g = Grid(np.zeros((20, 20), bool), resolution=0.01)
    assert err(plan, g, (0, 0), (5, 5), "astar", inflation_radius=65).code == "INVALID_REQUEST"
    assert err(plan, g, (0, 0), (5, 5), "astar", robot_radius_m=1.0).details["option"] == "robot_radius_m"
    for k in range(10):                       # a client walking through radii
        plan(g, (0, 0), (5, 5), "astar", inflation_radius=0.1 * k)
    assert len(g._cache) <= SEARCH_GRIDS_PER_MAP
