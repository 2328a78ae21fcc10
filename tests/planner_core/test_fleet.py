"""Fleet planning: every solver's plans hold to the rules (independent checker), CBS is
optimal (exact joint search), the dependency graph survives random delays, and bad fleets
get the documented errors."""
import random
import threading
import time

import numpy as np
import pytest

from planner_core import Grid
from planner_core.clock import stopped_by
from planner_core.errors import PlanningError
from planner_core.fleet import FLEET_ALGORITHMS, plan_fleet, validate_fleet
from planner_core.formats.movingai import parse_movingai
from tests.helpers.fleet import optimal_soc, simulate
from tests.helpers.grids import random_grid, read_scen

ALGORITHMS = list(FLEET_ALGORITHMS)


def _random_fleet(rng, h, w, density, n):
    blocked = random_grid(rng, h, w, density)
    free = np.argwhere(~blocked)
    if len(free) < 2 * n:
        return None
    s = rng.choice(len(free), n, replace=False)
    g = rng.choice(len(free), n, replace=False)
    starts = [(int(free[k][1]), int(free[k][0])) for k in s]
    goals = [(int(free[k][1]), int(free[k][0])) for k in g]
    return blocked, starts, goals


def _random_fleets(rng, rounds, side, robots, density):
    """``rounds`` draws of a random fleet: sides in ``[4, side)``, up to ``robots`` robots,
    obstacle density up to ``density``; the draws with too few free cells are left out."""
    for _ in range(rounds):
        h, w = int(rng.integers(4, side)), int(rng.integers(4, side))
        n = int(rng.integers(2, robots))
        inst = _random_fleet(rng, h, w, float(rng.uniform(0.0, density)), n)
        if inst is not None:
            yield inst


def _check(fp, blocked_fleet=None):
    """The plan passes the independent checker (by its robot model), and its metrics are
    the checker's."""
    n = len(fp.robots)
    blocked = fp.fleet.blocked if blocked_fleet is None else blocked_fleet
    k = fp.fleet.factor
    turning = fp.options.model == "rotation"
    rep = validate_fleet(blocked, [(r.start[0] // k, r.start[1] // k) for r in fp.robots],
                         [(r.goal[0] // k, r.goal[1] // k) for r in fp.robots],
                         [fp.cells(i) for i in range(n)],
                         headings=fp.headings if turning else None,
                         start_headings=[r.heading for r in fp.robots] if turning else None)
    assert rep.valid, rep.errors
    m = fp.metrics
    assert (m.sum_of_costs, m.sum_of_loss, m.makespan, m.lower_bound) == (
        rep.sum_of_costs, rep.sum_of_loss, rep.makespan, rep.lower_bound)
    assert m.lower_bound <= m.sum_of_loss <= m.sum_of_costs
    return rep


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_random_instances_pass_the_checker(algorithm):
    """1500 random fleets per solver: whatever a solver answers holds to the rules, and
    most are answered."""
    rng = np.random.default_rng(ALGORITHMS.index(algorithm))
    solved = failed = 0
    for blocked, starts, goals in _random_fleets(rng, 1500, 14,
                                                 7 if algorithm == "cbs" else 16, 0.3):
        robots = [(f"r{i}", s, g) for i, (s, g) in enumerate(zip(starts, goals))]
        try:
            fp = plan_fleet(Grid(blocked), robots, algorithm, time_limit_ms=20,
                            refine=bool(rng.integers(0, 2)), seed=int(rng.integers(0, 99)))
        except PlanningError as e:
            assert e.code in {"NO_VALID_PATH", "FLEET_UNSOLVED", "TIMEOUT"}, e
            failed += 1
            continue
        _check(fp)
        solved += 1
    assert solved >= 1000, (solved, failed)


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_rotation_plans_pass_the_checker(algorithm):
    """Robots with headings (MAPF_T): every solver's plans move forward or turn a quarter
    per step, by the independent checker, and cost at least the cell plan's lower bound."""
    rng = np.random.default_rng(40 + ALGORITHMS.index(algorithm))
    solved = 0
    for blocked, starts, goals in _random_fleets(rng, 150, 12,
                                                 5 if algorithm == "cbs" else 12, 0.25):
        robots = [(f"r{i}", s, g, int(rng.integers(0, 4)))
                  for i, (s, g) in enumerate(zip(starts, goals))]
        try:
            fp = plan_fleet(Grid(blocked), robots, algorithm, time_limit_ms=20, model="rotation")
        except PlanningError as e:
            assert e.code in {"NO_VALID_PATH", "FLEET_UNSOLVED", "TIMEOUT"}, e
            continue
        assert fp.headings is not None
        _check(fp)
        solved += 1
    assert solved >= 80, solved


@pytest.mark.parametrize("model", ["omni", "rotation"])
def test_what_admit_is_told_is_never_more_than_a_plan_holds(model):
    """``admit(points, waypoints)`` sees per robot no more path points and waypoints than
    the plan then answers with (counted here from its cells and waypoints)."""
    rng = np.random.default_rng(7)
    checked = 0
    for blocked, starts, goals in _random_fleets(rng, 120, 12, 10, 0.25):
        robots = [(f"r{i}", s, g, int(rng.integers(0, 4)))
                  for i, (s, g) in enumerate(zip(starts, goals))]
        told = {}
        try:
            fp = plan_fleet(Grid(blocked), robots, "lacam", time_limit_ms=20, model=model,
                            admit=lambda p, w: told.update(points=p, waypoints=w))
        except PlanningError:
            continue
        for i in range(len(robots)):
            assert told["points"][i] <= len(fp.cells(i)), (i, robots[i], fp.cells(i))
            assert told["waypoints"][i] <= len(fp.execution.waypoints[i]), (i, robots[i])
        checked += 1
    assert checked >= 80, checked


def test_checker_refuses_a_rotating_cycle_and_allows_a_train():
    """Four robots turning round a 2x2 square in one step rotate (refused unless
    rotations are allowed); three in a row each moving into the cell ahead is a train."""
    blocked = np.zeros((2, 4), bool)
    square = [[(0, 0), (1, 0)], [(1, 0), (1, 1)], [(1, 1), (0, 1)], [(0, 1), (0, 0)]]
    starts, goals = [p[0] for p in square], [p[1] for p in square]
    rep = validate_fleet(blocked, starts, goals, square)
    assert not rep.valid and any("rotate" in e for e in rep.errors)
    assert validate_fleet(blocked, starts, goals, square, rotations=True).valid
    train = [[(2, 0), (3, 0)], [(1, 0), (2, 0)], [(0, 0), (1, 0)]]
    rep = validate_fleet(blocked, [p[0] for p in train], [p[1] for p in train], train)
    assert rep.valid and rep.lower_bound == 3 and rep.sum_of_costs == 3


def test_rotation_checker_refuses_illegal_steps():
    """The checker's rotation rules: sideways moves, moves while turning, half turns."""
    blocked = np.zeros((3, 3), bool)
    ok = validate_fleet(blocked, [(0, 0)], [(1, 1)], [[(0, 0), (1, 0), (1, 0), (1, 1)]],
                        headings=[[0, 0, 1, 1]], start_headings=[0])
    assert ok.valid, ok.errors
    for path, heads in (([(0, 0), (0, 1)], [0, 0]),        # sideways
                        ([(0, 0), (1, 0)], [0, 1]),        # moves while turning
                        ([(0, 0), (0, 0)], [0, 2])):       # a half turn
        rep = validate_fleet(blocked, [(0, 0)], [path[-1]], [path], headings=[heads])
        assert not rep.valid


def test_scenario_fleets_pass_the_checker(movingai_dir):
    g = parse_movingai((movingai_dir / "random-32-32-10.map").read_text())
    scen = read_scen(movingai_dir / "random-32-32-10-random-1.scen")
    for algorithm, n in (("lacam", 200), ("pibt", 100), ("prioritized", 50), ("cbs", 12)):
        robots = [(f"r{i}", s, t) for i, (s, t, _) in enumerate(scen[:n])]
        fp = plan_fleet(g, robots, algorithm, time_limit_ms=3000)
        _check(fp)
        if algorithm == "cbs":
            assert fp.metrics.optimal and fp.metrics.suboptimality_bound == 1.0


def test_cbs_is_optimal_against_an_exact_joint_search():
    """Tiny fleets where a Dijkstra over joint states is feasible: CBS's sum of costs is
    the optimum, and no other solver beats it."""
    rng = np.random.default_rng(5)
    checked = 0
    while checked < 25:
        n = 2 if checked < 20 else 3
        inst = _random_fleet(rng, 3 if n == 3 else 4, 4, 0.2, n)
        if inst is None:
            continue
        blocked, starts, goals = inst
        best = optimal_soc(blocked, starts, goals)
        robots = [(f"r{i}", s, g) for i, (s, g) in enumerate(zip(starts, goals))]
        if best is None:
            with pytest.raises(PlanningError):
                plan_fleet(Grid(blocked), robots, "cbs", time_limit_ms=5000)
            continue
        fp = plan_fleet(Grid(blocked), robots, "cbs", time_limit_ms=5000)
        _check(fp)
        assert fp.metrics.sum_of_costs == best, (blocked, starts, goals)
        for other in ("lacam", "pibt", "prioritized"):
            try:
                op = plan_fleet(Grid(blocked), robots, other, time_limit_ms=200)
            except PlanningError:
                continue
            assert op.metrics.sum_of_costs >= best
        checked += 1


def test_cbs_bounds_every_solver_on_the_scenario(movingai_dir):
    g = parse_movingai((movingai_dir / "random-32-32-10.map").read_text())
    scen = read_scen(movingai_dir / "random-32-32-10-random-1.scen")
    for n in (10, 15, 20):
        robots = [(f"r{i}", s, t) for i, (s, t, _) in enumerate(scen[:n])]
        best = plan_fleet(g, robots, "cbs", time_limit_ms=10000)
        assert best.metrics.optimal
        for other in ("lacam", "pibt", "prioritized"):
            op = plan_fleet(g, robots, other, time_limit_ms=300)
            _check(op)
            assert op.metrics.sum_of_costs >= best.metrics.sum_of_costs, (n, other)


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_dependency_graph_survives_random_delays(algorithm):
    """Robots that follow their waypoints and wait for their dependencies, in random
    interleavings of their moves, never meet and never deadlock."""
    rng = np.random.default_rng(11)
    runs = 0
    while runs < 12:
        inst = _random_fleet(rng, 8, 10, 0.15, 4 if algorithm == "cbs" else 12)
        if inst is None:
            continue
        blocked, starts, goals = inst
        robots = [(f"r{i}", s, g) for i, (s, g) in enumerate(zip(starts, goals))]
        try:
            fp = plan_fleet(Grid(blocked), robots, algorithm, time_limit_ms=100)
        except PlanningError:
            continue
        ex = fp.execution
        cells = [fp.cells(i) for i in range(len(robots))]
        for seed in range(20):
            ok, why = simulate(cells, ex.waypoints, ex.depends_on, random.Random(seed))
            assert ok, why
        runs += 1


def test_waypoints_merge_waits_and_straight_runs():
    blocked = np.zeros((1, 8), bool)
    fp = plan_fleet(Grid(blocked), [("a", (0, 0), (5, 0))], "lacam", time_limit_ms=100)
    ex = fp.execution
    assert ex.waypoints[0][:, 0].tolist() == [fp.fleet.vertex_of(0, 0), fp.fleet.vertex_of(5, 0)]
    assert ex.depends_on[0] == [[], []]


def test_aisle_swap_shares_no_cell():
    """Two robots swap the ends of an aisle with one side pocket: the batch planner gave
    them the same cells; the fleet planner must not."""
    rows = ["#########",
            "#.......#",
            "####.####",
            "#########"]
    blocked = np.array([[c == "#" for c in r] for r in rows])
    robots = [("left", (1, 1), (7, 1)), ("right", (7, 1), (1, 1))]
    for algorithm in ALGORITHMS:
        try:
            fp = plan_fleet(Grid(blocked), robots, algorithm, time_limit_ms=300)
        except PlanningError as e:
            assert algorithm in ("pibt", "prioritized") and e.code == "FLEET_UNSOLVED"
            continue
        _check(fp)
        assert fp.metrics.sum_of_costs > 12  # one of them steps into the pocket


def test_fleet_errors_name_the_robots():
    blocked = np.zeros((6, 6), bool)
    blocked[2, 2] = True
    blocked[4:, 4] = True
    blocked[4, 4:] = True  # cell (5, 5) is walled off
    grid = Grid(blocked)

    def code(robots, **kw):
        with pytest.raises(PlanningError) as e:
            plan_fleet(grid, robots, **kw)
        return e.value.code, e.value.details

    c, d = code([("a", (0, 0), (1, 0)), ("b", (0, 0), (2, 0))])
    assert c == "ROBOTS_SHARE_CELL" and d["robots"] == ["a", "b"] and d["which"] == "start"
    c, d = code([("a", (0, 0), (1, 0)), ("b", (0, 1), (1, 0))])
    assert c == "ROBOTS_SHARE_CELL" and d["which"] == "goal"
    # the nearest free cells are the four a cell away; the first by y, then x, is (2, 1)
    assert code([("a", (2, 2), (1, 0))]) == ("START_OCCUPIED", {
        "robot": "a", "start": {"x": 2, "y": 2}, "nearest_free": {"x": 2, "y": 1},
        "distance": 1.0, "use": {"start": {"x": 2, "y": 1}}})
    assert code([("a", (0, 0), (2, 2))])[0] == "GOAL_OCCUPIED"
    assert code([("a", (9, 0), (1, 0))])[0] == "START_OUTSIDE_MAP"
    assert code([("a", (0, 0), (0, -1))])[0] == "GOAL_OUTSIDE_MAP"
    c, d = code([("a", (0, 0), (1, 0)), ("b", (0, 1), (5, 5))])
    assert c == "NO_VALID_PATH" and d["robot"] == "b"
    c, d = code([(f"r{i}", (i % 6, i // 6), (i % 6, i // 6)) for i in range(4)], max_robots=3)
    assert c == "TOO_MANY_ROBOTS" and d == {"robots": 4, "max_robots": 3}
    assert code([("a", (0, 0), (1, 0))], algorithm="nope")[0] == "INVALID_PLANNER"
    assert code([("a", (0, 0), (1, 0))], time_limit_ms=-1)[0] == "INVALID_REQUEST"
    assert code([("a", (0, 0), (1, 0))], colour="red")[0] == "INVALID_REQUEST"
    assert code([("a", (0, 0), (1, 0)), ("a", (0, 1), (2, 0))])[0] == "INVALID_REQUEST"
    assert code([])[0] == "INVALID_REQUEST"


def test_cbs_answers_timeout_past_its_budget(movingai_dir):
    g = parse_movingai((movingai_dir / "random-32-32-10.map").read_text())
    scen = read_scen(movingai_dir / "random-32-32-10-random-1.scen")
    robots = [(f"r{i}", s, t) for i, (s, t, _) in enumerate(scen[:150])]
    with pytest.raises(PlanningError) as e:
        plan_fleet(g, robots, "cbs", time_limit_ms=50)
    assert e.value.code == "TIMEOUT"


def test_robot_sized_cells():
    """cell_size_m plans on coarse cells, each blocked when any map cell in it (or within
    robot_radius_m of one) is; answers are in coarse cells and metres."""
    blocked = np.zeros((40, 50), bool)
    blocked[:, 25] = True
    blocked[12:28, 25] = False          # a doorway four coarse cells high
    blocked[5, 10] = blocked[30, 40] = True
    grid = Grid(blocked, resolution=0.05, origin=(1.0, -2.0))
    padded = np.ones((40, 52), bool)
    padded[:, :50] = blocked
    coarse = padded.reshape(10, 4, 13, 4).any(axis=(1, 3))   # independent coarsening
    starts = [(1, 1), (1, 37), (45, 2)]
    goals = [(45, 37), (46, 9), (1, 9)]
    robots = [(f"r{i}", s, g) for i, (s, g) in enumerate(zip(starts, goals))]
    fp = plan_fleet(grid, robots, "lacam", cell_size_m=0.2, time_limit_ms=300)
    assert fp.fleet.factor == 4
    assert np.array_equal(fp.fleet.blocked, coarse)
    _check(fp, coarse)
    x0, y0 = fp.cells(0)[0]
    assert (x0, y0) == (0, 0)
    assert tuple(fp.fleet.world(fp.cells(0))[0]) == pytest.approx(
        (1.0 + (x0 * 4 + 2) * 0.05, -2.0 + (40 - (y0 * 4 + 2)) * 0.05))
    wide = plan_fleet(grid, robots, "lacam", cell_size_m=0.2, robot_radius_m=0.1,
                      time_limit_ms=300)
    assert wide.fleet.blocked.sum() > fp.fleet.blocked.sum()
    _check(wide)
    with pytest.raises(PlanningError) as e:
        plan_fleet(Grid(blocked), robots, cell_size_m=0.2)
    assert e.value.code == "INVALID_REQUEST" and e.value.details["option"] == "cell_size_m"


@pytest.mark.parametrize("algorithm", ["lacam", "cbs", "prioritized", "pibt"])
def test_a_stop_ends_the_solver_at_its_next_budget_check(algorithm):
    """Work bound to a stop event (a cancelled job) ends soon after the event is set,
    long before its time limit, whichever loop it is in."""
    rng = np.random.default_rng(1)
    cells = rng.choice(400, 120, replace=False)
    robots = [(f"r{i}", (int(s % 20), int(s // 20)), (int(g % 20), int(g // 20)))
              for i, (s, g) in enumerate(zip(cells, rng.permutation(cells)))]
    grid = Grid(np.zeros((20, 20), bool))
    plan_fleet(grid, robots[:4], algorithm, time_limit_ms=1000)        # compiled
    stop, ended = threading.Event(), []

    def run():
        with stopped_by(stop):
            try:
                plan_fleet(grid, robots, algorithm, time_limit_ms=60_000)
            except PlanningError:
                pass
        ended.append(time.perf_counter())

    worker = threading.Thread(target=run)
    worker.start()
    time.sleep(0.3)
    stop.set()
    set_at = time.perf_counter()
    worker.join(20)
    assert ended, "the solver ran on after its stop"
    assert ended[0] - set_at < 5.0        # 60 s of budget left; the bench measures the lag


def test_timing_turns_for_thousands_of_robots_takes_memory_by_the_makespan():
    """5,000 robots on long paths: the timed plan's arrays grow with its makespan (they
    were sized by 4 x the sum of all path lengths x robots: 100 TB, a MemoryError)."""
    from planner_core.fleet.graph import fleet_grid
    from planner_core.fleet.turning import with_turns
    n, length = 5000, 200
    fg = fleet_grid(Grid(np.zeros((n, length + 1), bool)))
    paths = [fg.vertex[y * fg.width + np.arange(length + 1)].astype(np.int64)
             for y in range(n)]                          # each robot down its own row
    heads = np.full(n, 1, np.int64)                      # facing south: one turn each first
    vs, hs = with_turns(fg.nbrs.astype(np.int32), paths, heads)
    assert [len(v) for v in vs[:3]] == [length + 2] * 3  # a quarter turn, then the row
    assert all(int(h[-1]) == 0 for h in hs) and all(v[-1] == p[-1] for v, p in zip(vs, paths))


@pytest.mark.parametrize("cell_size_m", [None, 2.0])
def test_a_blocked_start_or_goal_names_the_nearest_free_cell_that_plans(cell_size_m):
    b = np.zeros((16, 16), bool)
    b[4:8, 4:8] = True
    grid = Grid(b, resolution=1.0) if cell_size_m else Grid(b)
    options = {"cell_size_m": cell_size_m} if cell_size_m else {}
    for robots in ([("a", (5, 5), (14, 14))], [("a", (0, 0), (6, 6))]):
        with pytest.raises(PlanningError) as refused:
            plan_fleet(grid, robots, "lacam", time_limit_ms=200, **options)
        d = refused.value.details
        which = "start" if refused.value.code == "START_OCCUPIED" else "goal"
        near = (d["use"][which]["x"], d["use"][which]["y"])
        assert not b[near[1], near[0]] and "nearest free cell" in refused.value.message
        rid, s, g = robots[0]
        fixed = [(rid, near, g)] if which == "start" else [(rid, s, near)]
        assert plan_fleet(grid, fixed, "lacam", time_limit_ms=200, **options).paths
