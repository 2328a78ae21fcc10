"""plan(): every error code of the library, degenerate queries, goal tolerance."""
import numpy as np
import pytest

from planner_core import ALGORITHMS, Grid, PlanningError, plan
from planner_core.budget import Deadline
from tests.helpers.oracle import distances

OPEN = Grid(np.zeros((5, 6), bool))


def code(fn, *a, **kw):
    with pytest.raises(PlanningError) as e:
        fn(*a, **kw)
    return e.value


@pytest.mark.parametrize("start,goal,expected", [
    ((-1, 0), (1, 1), "START_OUTSIDE_MAP"), ((6, 0), (1, 1), "START_OUTSIDE_MAP"),
    ((0, 0), (0, 5), "GOAL_OUTSIDE_MAP"), ((0, 0), (10**12, 1), "GOAL_OUTSIDE_MAP"),
])
def test_outside(start, goal, expected):
    e = code(plan, OPEN, start, goal, "astar")
    assert e.code == expected and {"width", "height"} <= set(e.details)


def test_occupied_and_no_path():
    b = np.zeros((5, 5), bool)
    b[:, 2] = True
    g = Grid(b)
    assert code(plan, g, (2, 0), (4, 4)).code == "START_OCCUPIED"
    assert code(plan, g, (0, 0), (2, 4)).code == "GOAL_OCCUPIED"
    for algo in ALGORITHMS:
        e = code(plan, g, (0, 0), (4, 4), algo)
        assert e.code == "NO_VALID_PATH" and e.details["expanded_nodes"] > 0


def test_unknown_cells_blocked_unless_allowed():
    b = np.zeros((3, 5), bool)
    u = np.zeros((3, 5), bool)
    u[:, 2] = True
    g = Grid(b, unknown=u)
    assert code(plan, g, (0, 1), (4, 1), "astar").code == "NO_VALID_PATH"
    assert code(plan, g, (2, 1), (4, 1), "astar").code == "START_OCCUPIED"
    r = plan(g, (0, 1), (4, 1), "astar", allow_unknown=True)
    assert r.metrics.length == 4


def test_timeout_and_expansion_budget():
    g = Grid(np.zeros((2000, 2000), bool))
    e = code(plan, g, (0, 0), (1999, 1999), "dijkstra", max_expansions=1000)
    assert e.code == "TIMEOUT" and e.details["expanded_nodes"] == 1000
    assert e.details["reason"] == "max_expansions"
    e = code(plan, g, (0, 0), (1999, 1999), "dijkstra", timeout_ms=5)
    assert e.code == "TIMEOUT" and e.details["reason"] == "deadline"
    assert 0 < e.details["expanded_nodes"] < 4_000_000
    # a caller's deadline bounds the plan as its own timeout_ms does, the earlier winning
    soon = Deadline.after_ms(5)
    e = code(plan, g, (0, 0), (1999, 1999), ALGORITHMS["dijkstra"], deadline=soon,
             timeout_ms=600_000)
    assert e.code == "TIMEOUT" and 0 < e.details["expanded_nodes"] < 4_000_000
    r = plan(g, (0, 0), (5, 5), "astar", deadline=Deadline.after_ms(60_000), timeout_ms=None)
    assert r.metrics.length > 0


def test_invalid_planner_and_options():
    assert code(plan, OPEN, (0, 0), (1, 1), "nope").code == "INVALID_PLANNER"
    bad = [dict(connectivity=6), dict(connectivity=True), dict(weight=0.5),
           dict(weight=float("nan")), dict(heuristic="cosine"), dict(smoothing="spline"),
           dict(connectivity=4, corner_cutting=True), dict(max_expansions=0),
           dict(timeout_ms=-1), dict(colour="red"), dict(corner_cutting="yes")]
    for opts in bad:
        e = code(plan, OPEN, (0, 0), (1, 1), "astar", **opts)
        assert e.code == "INVALID_REQUEST", opts
    # combinations an algorithm cannot honour
    assert code(plan, OPEN, (0, 0), (1, 1), "dijkstra", heuristic="octile").code == "INVALID_REQUEST"
    assert code(plan, OPEN, (0, 0), (1, 1), "bidirectional_astar", weight=2).code == "INVALID_REQUEST"
    assert code(plan, OPEN, (0, 0), (1, 1), "bidirectional_astar",
                heuristic="manhattan").code == "INVALID_REQUEST"
    # manhattan is admissible on a 4-connected grid
    assert plan(OPEN, (0, 0), (3, 3), "bidirectional_astar", connectivity=4).metrics.length == 6


@pytest.mark.parametrize("point", [(1.5, 0), ("a", 0), (None, 1), (True, 0), (float("inf"), 0),
                                   (1,), "xy"])
def test_bad_coordinates(point):
    assert code(plan, OPEN, point, (1, 1)).code == "INVALID_REQUEST"


def test_start_equals_goal_and_one_cell_grid():
    for algo in ALGORITHMS:
        r = plan(OPEN, (2, 2), (2, 2), algo)
        assert r.path == [(2, 2)] and r.metrics.length == 0 and r.metrics.turns_ge_45 == 0
    one = Grid(np.zeros((1, 1), bool))
    assert plan(one, (0, 0), (0, 0)).path == [(0, 0)]
    assert code(plan, Grid(np.ones((1, 1), bool)), (0, 0), (0, 0)).code == "START_OCCUPIED"


def test_empty_and_malformed_grids():
    for bad in (np.zeros((0, 3), bool), np.zeros(4, bool), np.zeros((2, 2, 2), bool)):
        assert code(Grid, bad).code == "INVALID_MAP"
    assert code(Grid, np.zeros((2, 2)), cost=np.full((2, 2), 0.5)).code == "INVALID_MAP"


def err(fn, *a, **kw):
    with pytest.raises(PlanningError) as e:
        fn(*a, **kw)
    return e.value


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


@pytest.mark.parametrize("start,goal,options", [
    ((7, 7), (15, 15), {}),                           # a start inside the obstacle
    ((1, 1), (7, 7), {}),                             # a goal inside it
    ((4, 4), (15, 15), {"inflation_radius": 1.5}),    # a start only the clearance blocks
    ((15, 15), (4, 4), {"inflation_radius": 1.5}),    # a goal only the clearance blocks
])
def test_an_occupied_endpoint_names_the_nearest_free_cell_and_what_plans_from_it(
        start, goal, options):
    b = np.zeros((20, 20), bool)
    b[5:10, 5:10] = True
    with pytest.raises(PlanningError) as refused:
        plan(Grid(b), start=start, goal=goal, algorithm="astar", **options)
    d = refused.value.details
    which = "start" if refused.value.code == "START_OCCUPIED" else "goal"
    free = (d["nearest_free"]["x"], d["nearest_free"]["y"])
    asked = start if which == "start" else goal
    assert abs(np.hypot(free[0] - asked[0], free[1] - asked[1]) - d["distance"]) < 1e-9
    use = d["use"]
    if which in use:                                  # send the free cell instead
        ends = {"start": free, "goal": goal} if which == "start" else \
            {"start": start, "goal": free}
        res = plan(Grid(b), algorithm="astar", **ends, **options)
    else:                                             # or the tolerance it names
        res = plan(Grid(b), start=start, goal=goal, algorithm="astar", **options, **use)
    assert res.path and (res.path[0] == free or res.path[-1] == free)
    assert str(next(iter(use))) in refused.value.message
