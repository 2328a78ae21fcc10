"""Each search kernel against independent references: scipy's Dijkstra for every movement
model, the published MovingAI lengths, and the path checker of tests.helpers.oracle."""
import math
import threading

import numpy as np
import pytest

from planner_core import Grid, PlanningError, plan
from planner_core.formats import load_map_file
from tests.helpers.grids import free_cells, read_scen
from tests.helpers.oracle import check_path, distances, random_queries, segment_clear

OPTIMAL = [("astar", {}), ("dijkstra", {}), ("bidirectional_astar", {}),
           ("astar", {"heuristic": "euclidean"}), ("astar", {"heuristic": "chebyshev"})]


MODELS = [dict(connectivity=8, corner_cutting=False), dict(connectivity=8, corner_cutting=True),
          dict(connectivity=4)]


@pytest.mark.parametrize("model", MODELS, ids=["8", "8cc", "4"])
def test_optimal_on_random_grids(model):
    rng = np.random.default_rng(7)
    conn, cc = model["connectivity"], model.get("corner_cutting", False)
    checked = 0
    for blocked, start, goal, want in random_queries(rng, 12, (8, 40), (0.1, 0.4), 3, 4,
                                                     conn, cc):
        grid = Grid(blocked)
        for algo, opts in OPTIMAL:
            try:
                r = plan(grid, start, goal, algo, **opts, **model)
            except PlanningError as e:
                assert e.code == "NO_VALID_PATH", e
                assert math.isinf(want), (algo, start, goal, want)
                continue
            assert r.optimal
            got = check_path(blocked, r.grid_path, start, goal, conn, cc)
            assert got == pytest.approx(want, abs=1e-9), (algo, opts, start, goal)
            assert r.metrics.grid_path_length == pytest.approx(got, abs=1e-9)
            checked += 1
    assert checked > 500


@pytest.mark.parametrize("name", ["den520d", "brc202d", "warehouse-20-40-10-2-2",
                                  "Berlin_1_256", "maze-128-128-1", "room-64-64-8"])
def test_optimal_on_movingai_maps(movingai_dir, name):
    grid = load_map_file(movingai_dir / f"{name}.map")
    rng = np.random.default_rng(11)
    starts = free_cells(grid.blocked, rng, 2)
    for start in starts:
        dist = distances(grid.blocked, start)
        reachable = np.argwhere(np.isfinite(dist))
        for i in rng.choice(len(reachable), size=4):
            gy, gx = (int(v) for v in reachable[i])
            for algo in ("astar", "dijkstra", "bidirectional_astar"):
                r = plan(grid, start, (gx, gy), algo)
                got = check_path(grid.blocked, r.grid_path, start, (gx, gy))
                assert got == pytest.approx(dist[gy, gx], abs=1e-6), (name, algo, start)


def test_movingai_scenario_published_lengths(movingai_dir):
    grid = load_map_file(movingai_dir / "random-32-32-10.map")
    queries = read_scen(movingai_dir / "random-32-32-10-random-1.scen")
    assert len(queries) == 461
    for start, goal, optimal in queries:
        for algo in ("astar", "dijkstra", "bidirectional_astar"):
            r = plan(grid, start, goal, algo)
            got = check_path(grid.blocked, r.grid_path, start, goal)
            assert got == pytest.approx(optimal, abs=1e-4), (algo, start, goal)


def test_non_optimal_variants_legal_and_not_shorter(movingai_dir):
    grid = load_map_file(movingai_dir / "random-64-64-20.map")
    rng = np.random.default_rng(3)
    variants = [("weighted_astar", {}), ("adaptive_astar", {}),
                ("astar", {"heuristic": "manhattan"}),
                ("astar", {"heuristic": "mean_euclid_manhattan", "weight": "adaptive"})]
    for start in free_cells(grid.blocked, rng, 6):
        dist = distances(grid.blocked, start)
        for goal in free_cells(grid.blocked, rng, 6):
            if not np.isfinite(dist[goal[1], goal[0]]) or start == goal:
                continue
            for algo, opts in variants:
                r = plan(grid, start, goal, algo, **opts)
                got = check_path(grid.blocked, r.grid_path, start, goal)
                assert got >= dist[goal[1], goal[0]] - 1e-9
                # smoothed waypoints: every segment clear by the exact reference
                assert r.path[0] == start and r.path[-1] == goal
                for a, b in zip(r.path, r.path[1:]):
                    assert segment_clear(grid.blocked, a, b), (algo, a, b)
                assert r.metrics.length <= r.metrics.grid_path_length + 1e-9


def test_weighted_astar_within_its_bound(movingai_dir):
    grid = load_map_file(movingai_dir / "room-64-64-8.map")
    rng = np.random.default_rng(5)
    for start in free_cells(grid.blocked, rng, 5):
        dist = distances(grid.blocked, start)
        for goal in free_cells(grid.blocked, rng, 5):
            opt = dist[goal[1], goal[0]]
            if not np.isfinite(opt):
                continue
            r = plan(grid, start, goal, "weighted_astar", weight=1.5)
            assert r.suboptimality_bound == 1.5
            assert r.metrics.grid_path_length <= 1.5 * opt + 1e-9


def test_adaptive_expands_fewer_nodes_than_euclidean_astar(movingai_dir, record_property):
    """The paper's claim, over the 461 scenario queries and 200 random pairs."""
    ratios = []
    for name, scen in (("random-32-32-10", True), ("room-64-64-8", False)):
        grid = load_map_file(movingai_dir / f"{name}.map")
        if scen:
            pairs = [(s, g) for s, g, _ in read_scen(movingai_dir / f"{name}-random-1.scen")]
        else:
            rng = np.random.default_rng(9)
            pairs = list(zip(free_cells(grid.blocked, rng, 200), free_cells(grid.blocked, rng, 200)))
        base = adaptive = 0
        for s, g in pairs:
            try:
                base += plan(grid, s, g, "astar", heuristic="euclidean").metrics.expanded_nodes
                adaptive += plan(grid, s, g, "adaptive_astar").metrics.expanded_nodes
            except PlanningError as e:
                assert e.code == "NO_VALID_PATH"
        ratios.append(adaptive / base)
        record_property(f"adaptive_over_euclidean_expansions_{name}", adaptive / base)
        print(f"{name}: adaptive/euclidean expanded nodes = {adaptive}/{base} = {adaptive / base:.3f}")
    assert all(r < 1.0 for r in ratios)


def test_same_answers_from_many_threads(movingai_dir):
    grid = load_map_file(movingai_dir / "den520d.map")
    rng = np.random.default_rng(2)
    queries = list(zip(free_cells(grid.blocked, rng, 16), free_cells(grid.blocked, rng, 16)))

    def run():
        out = []
        for s, g in queries:
            try:
                r = plan(grid, s, g, "astar")
                out.append((r.grid_path, r.metrics.expanded_nodes))
            except PlanningError as e:
                out.append(e.code)
        return out

    expected = run()
    results = [None] * 4

    def worker(i):
        results[i] = run()

    threads = [threading.Thread(target=worker, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(r == expected for r in results)


def err(fn, *a, **kw):
    with pytest.raises(PlanningError) as e:
        fn(*a, **kw)
    return e.value


# ------------------------------------------------------------------------------ JPS
JUMPERS = ["jps", "jps_plus"]


@pytest.mark.parametrize("algorithm", JUMPERS)
def test_jps_optimal_on_random_grids(algorithm):
    rng = np.random.default_rng(21)
    checked = 0
    for blocked, start, goal, want in random_queries(rng, 40, (5, 40), (0.05, 0.45), 3, 5):
        try:
            r = plan(Grid(blocked), start, goal, algorithm)
        except PlanningError as e:
            assert e.code == "NO_VALID_PATH" and math.isinf(want), (start, goal)
            continue
        got = check_path(blocked, r.grid_path, start, goal)
        assert got == pytest.approx(want, abs=1e-9), (start, goal)
        assert r.metrics.length == pytest.approx(got)
        checked += 1
    assert checked > 300


@pytest.mark.parametrize("algorithm", JUMPERS)
def test_jps_scenario_published_lengths(movingai_dir, algorithm):
    grid = load_map_file(movingai_dir / "random-32-32-10.map")
    for start, goal, optimal in read_scen(movingai_dir / "random-32-32-10-random-1.scen"):
        r = plan(grid, start, goal, algorithm)
        assert check_path(grid.blocked, r.grid_path, start, goal) == pytest.approx(optimal, abs=1e-4)


@pytest.mark.parametrize("algorithm", JUMPERS)
@pytest.mark.parametrize("name", ["den520d", "brc202d", "Berlin_1_256", "maze-128-128-1",
                                  "warehouse-10-20-10-2-1", "warehouse-20-40-10-2-2"])
def test_jps_optimal_on_movingai(movingai_dir, name, algorithm):
    grid = load_map_file(movingai_dir / f"{name}.map")
    rng = np.random.default_rng(4)
    for start in free_cells(grid.blocked, rng, 2):
        dist = distances(grid.blocked, start)
        reach = np.argwhere(np.isfinite(dist))
        for i in rng.choice(len(reach), size=6):
            gy, gx = (int(v) for v in reach[i])
            r = plan(grid, start, (gx, gy), algorithm)
            assert check_path(grid.blocked, r.grid_path, start, (gx, gy)) == pytest.approx(
                dist[gy, gx], abs=1e-6)


@pytest.mark.parametrize("algorithm", JUMPERS)
def test_jps_refuses_what_it_cannot_honour(algorithm):
    g = Grid(np.zeros((4, 4), bool))
    assert err(plan, g, (0, 0), (3, 3), algorithm, connectivity=4).details["option"] == \
        "connectivity"
    assert err(plan, g, (0, 0), (3, 3), algorithm, corner_cutting=True).code == "INVALID_REQUEST"
    gc = Grid(np.zeros((4, 4), bool), cost=np.full((4, 4), 2.0))
    assert err(plan, gc, (0, 0), (3, 3), algorithm).details["option"] == "uniform_cost"
    assert err(plan, g, (0, 0), (3, 3), algorithm, heuristic="manhattan").code == \
        "INVALID_REQUEST"


def test_jps_plus_after_an_edit_uses_a_new_table():
    g = Grid(np.zeros((20, 20), bool))
    assert plan(g, (0, 10), (19, 10), "jps_plus").metrics.length == 19
    wall = g.blocked.copy()
    wall[0:19, 10] = True
    e = g.edited(wall, None, None, (10, 0, 10, 18))
    r = plan(e, (0, 10), (19, 10), "jps_plus")
    want = distances(wall, (0, 10))[10, 19]
    assert check_path(wall, r.grid_path, (0, 10), (19, 10)) == pytest.approx(want)
    assert r.metrics.length == pytest.approx(want) and want > 19


# ------------------------------------------------------------------------------ Theta*
@pytest.mark.parametrize("model", [dict(), dict(corner_cutting=True), dict(connectivity=4)],
                         ids=["8", "8cc", "4"])
def test_theta_star_segments_clear_and_never_longer_than_grid_optimal(model):
    rng = np.random.default_rng(8)
    conn, cc = model.get("connectivity", 8), model.get("corner_cutting", False)
    shorter = 0
    for blocked, start, goal, want in random_queries(rng, 25, (6, 30), (0.1, 0.35), 2, 4,
                                                     conn, cc):
        try:
            r = plan(Grid(blocked), start, goal, "theta_star", **model)
        except PlanningError as e:
            assert e.code == "NO_VALID_PATH" and math.isinf(want)
            continue
        assert r.path[0] == start and r.path[-1] == goal
        for a, b in zip(r.path, r.path[1:]):
            assert segment_clear(blocked, a, b, cc), (a, b)
        assert r.metrics.length <= want + 1e-9
        shorter += r.metrics.length < want - 1e-9
    assert shorter > 20
