"""The lifelong planner by operations (EPIBT and LNS, heading-aware tables, guidance):
its tables against scipy's Dijkstra over the rotation model's states, its joint actions
against the LoRR simulator's rules, and one test per technique that fails without it."""
import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from planner_bench.lorr import Instance, Simulation
from planner_core import Grid
from planner_core.fleet import guidance
from planner_core.fleet.epibt import candidates, lns, operation_paths, operation_worth, \
    operations, pibt, start
from planner_core.fleet.goal_tables import GoalTables
from planner_core.fleet.graph import fleet_grid
from planner_core.fleet.lifelong import LifelongPlanner
from tests.helpers.grids import random_grid


def state_oracle(fg, costs, goal):
    """Cost from every state (v, h) to stand on ``goal``: scipy's Dijkstra on the
    reversed graph of the rotation model's actions (F at ``costs[v, h]``, turns at 1)."""
    nv = fg.size
    rows, cols, w = [], [], []
    for v in range(nv):
        for h in range(4):
            s = 4 * v + h
            u = fg.nbrs[v, h]
            if u >= 0:
                rows.append(4 * u + h), cols.append(s), w.append(float(costs[v, h]))
            for t in (1, 3):
                rows.append(4 * v + (h + t) % 4), cols.append(s), w.append(1.0)
    g = csr_matrix((w, (rows, cols)), shape=(4 * nv, 4 * nv))
    return dijkstra(g, indices=[4 * goal + h for h in range(4)], min_only=True)


@pytest.mark.parametrize("kind", guidance.KINDS + ("given",))
@pytest.mark.parametrize("seed", range(4))
def test_heading_tables_equal_scipys_dijkstra_over_the_states(kind, seed):
    rng = np.random.default_rng(seed)
    fg = fleet_grid(Grid(random_grid(rng, 13, 17, 0.25)))
    costs = guidance.build(kind, fg.cells, fg.width) if kind != "given" else \
        guidance.check(rng.integers(1, 40, (fg.size, 4)), fg.size)
    tables = GoalTables(fg.nbrs, 4, costs=costs, threads=1 + seed % 2)
    goals = rng.choice(fg.size, 4, replace=False)
    slots = tables.slots(goals)
    for g, s in zip(goals, slots):
        want = state_oracle(fg, costs, int(g))
        got = tables.slab[s].astype(float)
        got[got == tables.unreachable] = np.inf
        np.testing.assert_array_equal(got, want)
    best = tables.distances(slots, np.arange(fg.size))
    assert (best[0] == tables.slab[slots[0]].reshape(-1, 4).min(axis=1)).all()


def test_rows_guidance_makes_moves_against_the_flow_dearer():
    fg = fleet_grid(Grid(np.zeros((6, 6), bool)))
    costs = guidance.build("rows", fg.cells, fg.width)
    v = fg.vertex_of(2, 2)                      # row 2 flows east, column 2 south
    assert (costs[v] == [1, 1, guidance.AGAINST, guidance.AGAINST]).all()
    tables = GoalTables(fg.nbrs, 2, costs=costs)
    east, west = tables.slots(np.array([fg.vertex_of(5, 2), fg.vertex_of(0, 2)]))
    here = 4 * v
    assert tables.slab[east, here] == 3                       # three moves with the flow
    assert tables.slab[west, here + 2] == 2 * guidance.AGAINST  # two moves against it
    with pytest.raises(ValueError, match="one of none, rows"):
        guidance.build("spiral", fg.cells, fg.width)
    with pytest.raises(ValueError):
        guidance.check(np.zeros((fg.size, 4), int), fg.size)


def sim_of(blocked, starts, tasks):
    return Simulation(Instance("t", blocked, starts, tasks, 1, "roundrobin", "m"))


def observed(sim, cols):
    """The robots' cells and their goals' cells, ``(x, y)`` rows, as a planner is told."""
    g = sim.goals()
    return (np.stack([sim.loc % cols, sim.loc // cols], 1),
            np.stack([g % cols, g // cols], 1))


def run(sim, planner, steps, cols, budget_ms=1000.0):
    for _ in range(steps):
        cells, goals = observed(sim, cols)
        actions, rep = planner.step(cells, sim.head, goals, budget_ms)
        assert sim.check(actions) is None, (sim.check(actions), sim.t)
        assert rep.cancelled == 0                     # legal as planned
        sim.step(actions)
    return sim


@pytest.mark.parametrize("seed", range(10))
def test_operation_steps_are_valid_under_the_lorr_rules(seed):
    rng = np.random.default_rng(seed)
    h, w = int(rng.integers(4, 14)), int(rng.integers(4, 14))
    blocked = random_grid(rng, h, w, 0.2)
    free = np.flatnonzero(~blocked.ravel())
    n = min(int(rng.integers(2, 40)), len(free) - 1)
    if n < 2:
        pytest.skip("too few free cells")
    sim = sim_of(blocked, rng.choice(free, n, replace=False), rng.choice(free, 50 * n))
    planner = LifelongPlanner(Grid(blocked), n, "rotation", seed=seed, operations=True,
                              guidance=["none", "rows"][seed % 2], rollouts=2, threads=2)
    run(sim, planner, 100, w)
    assert sim.all_valid and sim.finished > 0


def dense_instance(seed=3, n=60):
    rng = np.random.default_rng(seed)
    blocked = random_grid(rng, 16, 16, 0.15)
    free = np.flatnonzero(~blocked.ravel())
    return blocked, rng.choice(free, n, replace=False), rng.choice(free, 40 * n)


def errands(operations, rollouts=2, guide="none", steps=150, seed=3, n=60):
    blocked, starts, tasks = dense_instance(seed, n)
    planner = LifelongPlanner(Grid(blocked), n, "rotation", seed=0, operations=operations,
                              guidance=guide, rollouts=rollouts,
                              horizon=0 if operations else 5, threads=2)
    return run(sim_of(blocked, starts, tasks), planner, steps, blocked.shape[1]).finished


def test_operations_finish_more_errands_than_pibt_over_the_cells():
    # the same instance and seed, a fixed count of rollouts or LNS runs: no clock in it
    ops, cells = errands(True), errands(False)
    assert ops >= 1.15 * cells, (ops, cells)


def test_lns_raises_what_the_pass_alone_finishes():
    with_lns = errands(True, rollouts=4)
    blocked, starts, tasks = dense_instance()
    planner = LifelongPlanner(Grid(blocked), 60, "rotation", operations=True, lns=False,
                              threads=1)
    alone = run(sim_of(blocked, starts, tasks), planner, 150, blocked.shape[1]).finished
    assert with_lns > alone, (with_lns, alone)


def test_the_same_seed_and_runs_answer_alike_on_any_machine():
    blocked, starts, tasks = dense_instance()
    answers = []
    for threads in (1, 2):
        planner = LifelongPlanner(Grid(blocked), 60, "rotation", operations=True,
                                  rollouts=3, threads=threads)
        sim = run(sim_of(blocked, starts, tasks), planner, 40, blocked.shape[1])
        answers.append((sim.finished, sim.loc.tolist(), sim.head.tolist()))
    assert answers[0] == answers[1]


def test_the_next_step_starts_from_the_carried_operations():
    """A step whose pass is cut at once still answers a legal joint action: the robots'
    operations of the step before, shifted by the action they made."""
    blocked, starts, tasks = dense_instance()
    OPERATIONS, NEXT = operations(3)
    fg = fleet_grid(Grid(blocked))
    costs = guidance.build("none", fg.cells, fg.width)
    tables = GoalTables(fg.nbrs, 60, costs=costs)
    pos = fg.vertex[starts]
    head = np.zeros(60, np.int64)
    goal = fg.vertex[tasks[:60]]
    slot = tables.slots(goal)
    cells, edges, end = operation_paths(fg.nbrs, pos, head, OPERATIONS)
    sd = operation_worth(cells, end, goal, slot, tables.slab, tables.unreachable)
    cand, m = candidates(sd, OPERATIONS, np.full(60, -1))
    desires = np.zeros(60, np.int64)
    prio = tables.slab[slot, pos * 4 + head].astype(np.float64)
    order = np.argsort(prio, kind="stable")
    power = np.ones(60)
    used_pos, used_edge, score = start(desires, cells, edges, sd, power, fg.size)
    occ_now = np.full(fg.size, -1)
    occ_now[pos] = np.arange(60)
    rules = (occ_now, pos, True)
    assert pibt(order, desires, cells, edges, used_pos, used_edge, sd, cand, m, power,
                prio, score, 0.0, rules) == 60
    moved = (OPERATIONS[desires, 0] == 0).sum()
    assert moved > 10
    before = score[0]
    lns(7, 600, desires, cells, edges, used_pos, used_edge, sd, cand, m, power, prio, score,
        0.0, rules)
    assert score[0] >= before                       # LNS never keeps a worse change
    # every robot's operation is conflict-free at every depth
    for d in range(3):
        at = cells[np.arange(60), desires, d]
        assert len(set(at.tolist())) == 60
    # the carried operations, from where the first actions lead, are conflict-free too
    nxt = NEXT[desires]
    sim = sim_of(blocked, starts, tasks)
    actions = OPERATIONS[desires, 0]
    assert sim.check(actions) is None
    sim.step(actions)
    cells2, _, end2 = operation_paths(fg.nbrs, fg.vertex[sim.loc], sim.head, OPERATIONS)
    assert (end2[np.arange(60), nxt] >= 0).all()
    for d in range(2):
        assert (cells2[np.arange(60), nxt, d] == cells[np.arange(60), desires, d + 1]).all()


def test_operations_refuse_the_models_they_do_not_plan():
    blocked = np.zeros((5, 5), bool)
    for kw in ({"model": "omni"},):
        args = {"model": "rotation", **kw}
        with pytest.raises(ValueError, match="operations plan the rotation model"):
            LifelongPlanner(Grid(blocked), 2, args.pop("model"), operations=True, **args)


@pytest.mark.parametrize("seed", range(4))
def test_robots_that_may_not_follow_get_windows_legal_action_after_action(seed):
    """A session's rule: no robot enters a cell a robot stands on, at every joint action
    of the window (the checker, cell by cell, shares no code with the planner), with late
    robots held to the move they owe."""
    from tests.planner_core.test_lifelong import random_instance, rotation_errors
    rng = np.random.default_rng(900 + seed)
    blocked, starts, tasks = random_instance(rng, 12, 12, int(rng.integers(6, 30)))
    n = len(starts)
    sim = sim_of(blocked, starts, tasks)
    planner = LifelongPlanner(Grid(blocked), n, "rotation", seed=seed, follow=False,
                              window=3, replan=True, rollouts=2, operations=True,
                              guidance="rows", threads=2)
    cols = blocked.shape[1]
    owed = np.full(n, -1)
    held = moved = 0
    for t in range(120):
        cells, goals = observed(sim, cols)
        actions, rep = planner.step(cells, sim.head, goals, 5000.0, fixed=owed, seed=t)
        assert rep.cancelled == 0 and (actions[owed >= 0] == owed[owed >= 0]).all()
        window = np.concatenate([actions[None], planner.committed])
        assert len(window) == 3
        c, h = cells, sim.head
        for joint in window:                          # the whole window, as answered
            errors, c, h = rotation_errors(blocked, c, h, joint, follow=False)
            assert not errors, (errors, t)
        held += int((owed >= 0).sum())
        late = rng.random(n) < 0.2
        done = actions.copy()
        done[late] = 3
        errors, _, _ = rotation_errors(blocked, cells, sim.head, done, follow=False)
        assert not errors, (errors, t)
        moved += int((done == 0).sum())
        sim.step(done)
        owed = np.where(late & (actions != 3), actions, -1)
    assert held > 20 and moved > 100 and sim.all_valid and sim.finished > 0


def test_a_fresh_operations_planner_answers_as_a_used_one_with_the_step_seed():
    """What a fleet session needs on any replica: every step planned afresh (nothing
    carried), a fixed count of LNS runs, the draws from the step's number."""
    blocked, starts, tasks = dense_instance(n=40)

    def planner():
        return LifelongPlanner(Grid(blocked), 40, "rotation", follow=False, window=3,
                               replan=True, rollouts=3, operations=True, guidance="rows")
    used = planner()
    sim = sim_of(blocked, starts, tasks)
    cols = blocked.shape[1]
    for t in range(40):
        cells, goals = observed(sim, cols)
        actions, _ = used.step(cells, sim.head, goals, 5000.0, seed=t)
        window = np.concatenate([actions[None], used.committed])
        fresh = planner()
        first, _ = fresh.step(cells, sim.head, goals, 900.0 + t, seed=t)
        assert (window == np.concatenate([first[None], fresh.committed])).all(), t
        sim.step(actions)
    assert sim.all_valid and sim.finished > 0


def test_without_following_operations_finish_more_than_pibt_over_the_cells():
    """The session's rules (no following, windows of 3, every step afresh, fixed counts):
    operations against PIBT over the cells with rollouts, same instance."""
    blocked, starts, tasks = dense_instance(n=40)
    done = {}
    for ops in (True, False):
        planner = LifelongPlanner(Grid(blocked), 40, "rotation", follow=False, window=3,
                                  replan=True, rollouts=3, operations=ops,
                                  horizon=0 if ops else 5, guidance="rows", threads=2)
        sim = sim_of(blocked, starts, tasks)
        cols = blocked.shape[1]
        for t in range(150):
            cells, goals = observed(sim, cols)
            actions, _ = planner.step(cells, sim.head, goals, 5000.0, seed=t)
            sim.step(actions)
        assert sim.all_valid
        done[ops] = sim.finished
    assert done[True] >= 1.15 * done[False], done


def instance(seed, h, w, n, density=0.2):
    rng = np.random.default_rng(seed)
    blocked = random_grid(rng, h, w, density)
    free = np.flatnonzero(~blocked.ravel())
    return blocked, rng.choice(free, n, replace=False), rng.choice(free, 40 * n)


def test_one_way_rows_finish_more_errands_than_no_guidance():
    """Guidance: the same instances, seeds and LNS runs, with and without one-way rows."""
    done = {}
    for kind in ("none", "rows"):
        done[kind] = 0
        for seed in range(3):
            blocked, starts, tasks = instance(seed, 12, 24, 60)
            planner = LifelongPlanner(Grid(blocked), 60, "rotation", operations=True,
                                      guidance=kind, rollouts=2, threads=2)
            done[kind] += run(sim_of(blocked, starts, tasks), planner, 150, 24).finished
    assert done["rows"] >= 1.07 * done["none"], done


def test_a_guidance_of_ones_own_is_planned_on_and_checked():
    blocked, starts, tasks = instance(0, 8, 10, 6)
    fg = fleet_grid(Grid(blocked))
    mine = guidance.build("rows", fg.cells, fg.width)
    answers = []
    for g in ("rows", mine):
        planner = LifelongPlanner(Grid(blocked), 6, "rotation", operations=True,
                                  guidance=g, rollouts=2, threads=1)
        sim = run(sim_of(blocked, starts, tasks), planner, 30, 10)
        answers.append((sim.finished, sim.loc.tolist()))
    assert answers[0] == answers[1]
    for bad in (mine[:-1], mine * 0, mine.astype(float)):
        with pytest.raises(ValueError, match="guidance"):
            LifelongPlanner(Grid(blocked), 6, "rotation", operations=True, guidance=bad)


def test_throttled_robots_give_way_to_those_near_their_goals():
    """Throttling: the robots farthest from their goals go last and evict no one, so the
    ones near their goals move more often (the same instance, seed and LNS runs)."""
    blocked, starts, tasks = instance(1, 16, 16, 110)
    moves = {}
    for throttle in (0.0, 0.3):
        planner = LifelongPlanner(Grid(blocked), 110, "rotation", operations=True,
                                  guidance="rows", rollouts=2, threads=2,
                                  throttle=throttle)
        sim = sim_of(blocked, starts, tasks)
        near = 0
        for _ in range(60):
            cells, goals = observed(sim, 16)
            slot = planner.tables.slots(planner.fg.vertex[sim.goals()])
            d = planner.tables.slab[slot, planner.fg.vertex[sim.loc] * 4 + sim.head]
            actions, _ = planner.step(cells, sim.head, goals, 1000.0)
            near += int((actions[d < np.quantile(d, 0.7)] == 0).sum())
            assert sim.check(actions) is None
            sim.step(actions)
        moves[throttle] = near
    assert moves[0.3] > 1.02 * moves[0.0], moves


def test_auto_depth_plans_shorter_operations_the_denser_the_fleet():
    """Each band of ``DEPTHS`` up to its share of the free cells, then the next, and
    ``SHALLOW`` past the last (the benchmark's denser instances finished more with shorter
    operations); a given depth is kept."""
    from planner_core.fleet.lifelong import DEPTHS, SHALLOW, operation_depth
    blocked, _, _ = dense_instance()
    free = int((~blocked).sum())
    wants = [6, 5, 4, 3]
    assert [d for _, d in DEPTHS] + [SHALLOW] == wants
    for (share, want), after in zip(DEPTHS, wants[1:]):
        most = int(share * free)
        for n, d in ((most, want), (most + 1, after)):
            planner = LifelongPlanner(Grid(blocked), n, "rotation", operations=True,
                                      depth="auto")
            assert planner.depth == d == operation_depth("auto", n, free), (n, d)
            assert planner.ops.operations.shape[1] == d     # its operations' actions
    assert LifelongPlanner(Grid(blocked), free - 1, "rotation", operations=True,
                           depth=6).depth == 6


def test_crowded_fleets_pay_more_against_the_flow_of_the_rows():
    """Past ``CROWDED`` robots per free cell a move against the flow of ``rows`` costs
    ``CROWDED_AGAINST`` (the dense instances jammed less over long runs), up to it the
    default; with the flow 1 either way, and the tables are built on those costs."""
    from planner_core.fleet.lifelong import CROWDED, CROWDED_AGAINST
    blocked, _, _ = dense_instance()
    free = int((~blocked).sum())
    most = int(CROWDED * free)
    assert CROWDED_AGAINST > guidance.AGAINST
    for n, against in ((most, guidance.AGAINST), (most + 1, CROWDED_AGAINST)):
        planner = LifelongPlanner(Grid(blocked), n, "rotation", operations=True,
                                  guidance="rows")
        costs = planner.tables.costs
        assert sorted(np.unique(costs)) == [1, against], n
        fg = planner.fg
        assert (costs == guidance.build("rows", fg.cells, fg.width, against)).all()


def shelves(rows=4, cols=6):
    """A warehouse floor: blocks of shelves 3 wide and 2 deep, one-wide aisles between
    them, a free border."""
    b = np.zeros((3 * rows + 1, 4 * cols + 1), bool)
    for r in range(rows):
        for c in range(cols):
            b[3 * r + 1:3 * r + 3, 4 * c + 1:4 * c + 4] = True
    return b


def test_corridors_are_counted_as_cells_with_two_opposite_neighbours():
    line = fleet_grid(Grid(np.zeros((1, 10), bool)))
    assert guidance.corridor_share(line.nbrs) == 0.8            # all but the two ends
    assert guidance.corridor_share(fleet_grid(Grid(np.zeros((5, 5), bool))).nbrs) == 0.0
    posts = np.zeros((3, 5), bool)
    posts[1, 1] = posts[1, 3] = True        # 13 free cells; corridors: (1, 0), (3, 0),
    grid = fleet_grid(Grid(posts))          # (0, 1), (2, 1), (4, 1), (1, 2), (3, 2)
    assert guidance.corridor_share(grid.nbrs) == 7 / 13


def test_auto_guidance_plans_lanes_on_corridors_sparse_fleet_or_not():
    """Where :data:`CORRIDORS` of the cells are one-wide corridors ``auto`` plans lanes;
    elsewhere sparse fleets (the LNS over paths) plan without one-way rows and dense ones
    with them."""
    from planner_core.fleet.lifelong import CORRIDORS
    open_floor, floor = np.zeros((13, 25), bool), shelves()
    assert guidance.corridor_share(fleet_grid(Grid(floor)).nbrs) >= CORRIDORS
    for blocked, n, want in ((open_floor, 10, "none"), (open_floor, 200, "rows"),
                             (floor, 10, "lanes"), (floor, 150, "lanes")):
        planner = LifelongPlanner(Grid(blocked), n, "rotation", operations=True,
                                  horizon=20, guidance="auto")
        assert planner.guidance == want, (n, want)
        assert bool(planner.ops.horizon) == (n <= 0.3 * planner.fg.size)


def test_the_tables_leave_a_step_the_time_its_last_pass_took():
    """A step builds its new tables only until the time the last step's pass took is
    left of its budget: after a pass longer than the budget, none; after a short one,
    all."""
    blocked, starts, tasks = dense_instance()
    planner = LifelongPlanner(Grid(blocked), 60, "rotation", operations=True, rollouts=2)
    width = blocked.shape[1]
    cells = np.stack([starts % width, starts // width], axis=1)
    goals = np.stack([tasks[:60] % width, tasks[:60] // width], axis=1)
    planner.ops.pass_s = 5.0
    _, report = planner.step(cells, np.zeros(60, np.int64), goals, budget_ms=200)
    assert report.tables_built == 0
    planner.ops.pass_s = 0.0
    _, report = planner.step(cells, np.zeros(60, np.int64), goals, budget_ms=60000)
    assert report.tables_built == len(set(tasks[:60].tolist()))   # 2 LNS runs, not 60 s


def test_lanes_alternate_the_aisles_that_rows_give_one_flow():
    """On a shelf floor every aisle column is even, so ``rows`` sends them all south;
    ``lanes`` alternates them in order. The corridor rows alternate under both."""
    floor = shelves()
    fg = fleet_grid(Grid(floor))
    x, y = fg.cells % fg.width, fg.cells // fg.width
    rows, lanes = (guidance.build(k, fg.cells, fg.width) for k in ("rows", "lanes"))

    def south(costs, col):                 # its moves north are the dear ones
        return bool((costs[x == col, 3] > 1).all())

    def east(costs, row):
        return bool((costs[y == row, 2] > 1).all())
    aisles, corridors = range(0, floor.shape[1], 4), range(0, floor.shape[0], 3)
    assert [south(rows, c) for c in aisles] == [True] * 7
    assert [south(lanes, c) for c in aisles] == [True, False] * 3 + [True]
    assert [east(rows, r) for r in corridors] == [east(lanes, r) for r in corridors] == \
        [True, False, True, False, True]
