"""The lifelong planner never answers an invalid joint action, over many random small
instances and both robot models; the checkers here (the LoRR simulator's rules for
rotation, a plain one for omni) share no code with it."""
import numpy as np
import pytest

from planner_bench.lorr import Instance, Simulation
from planner_core import Grid
from planner_core.fleet.lifelong import TIMED_OUT, LifelongPlanner
from planner_core.fleet.models import ACTIONS, OMNI, ROTATION
from tests.helpers.grids import random_grid

STEP = {(1, 0): 0, (0, 1): 1, (-1, 0): 2, (0, -1): 3}


def omni_errors(blocked, cells, actions, follow):
    """Why a joint omni action is illegal (empty: legal), checked cell by cell."""
    h, w = blocked.shape
    moves = [(1, 0), (0, 1), (-1, 0), (0, -1), (0, 0)]
    now = [tuple(c) for c in cells.tolist()]
    nxt = []
    errors = []
    for i, (c, a) in enumerate(zip(now, actions)):
        dx, dy = moves[a]
        x, y = c[0] + dx, c[1] + dy
        if not (0 <= x < w and 0 <= y < h) or blocked[y, x]:
            errors.append(f"robot {i} leaves the free cells")
        nxt.append((x, y))
    if len(set(nxt)) < len(nxt):
        errors.append("two robots end on one cell")
    where = {c: i for i, c in enumerate(now)}
    for i, (a, b) in enumerate(zip(now, nxt)):
        j = where.get(b)
        if j is not None and j != i and nxt[j] == a:
            errors.append(f"robots {i} and {j} swap")
        if j is not None and j != i and not follow and a != b:
            errors.append(f"robot {i} follows robot {j}")
    return errors


def random_instance(rng, h, w, n):
    blocked = random_grid(rng, h, w, 0.2)
    free = np.flatnonzero(~blocked.ravel())
    if len(free) < n + 1:
        return None
    return blocked, rng.choice(free, n, replace=False), rng.choice(free, 50 * n)


@pytest.mark.parametrize("seed", range(12))
def test_rotation_steps_are_valid_under_the_lorr_rules(seed):
    rng = np.random.default_rng(seed)
    made = random_instance(rng, int(rng.integers(4, 14)), int(rng.integers(4, 14)),
                           int(rng.integers(2, 30)))
    if made is None:
        pytest.skip("too few free cells")
    blocked, starts, tasks = made
    n = len(starts)
    sim = Simulation(Instance("t", blocked, starts, tasks, 1, "roundrobin", "m"))
    planner = LifelongPlanner(Grid(blocked), n, "rotation", seed=seed)
    cols = blocked.shape[1]
    for _ in range(120):
        cells = np.stack([sim.loc % cols, sim.loc // cols], 1)
        g = sim.goals()
        goals = np.stack([g % cols, g // cols], 1)
        actions, rep = planner.step(cells, sim.head, goals, 1000.0)
        assert sim.check(actions) is None, (sim.check(actions), sim.t)
        sim.step(actions)
    assert sim.all_valid and sim.finished > 0


@pytest.mark.parametrize("follow", [True, False])
@pytest.mark.parametrize("seed", range(8))
def test_omni_steps_are_valid(seed, follow):
    rng = np.random.default_rng(100 + seed)
    made = random_instance(rng, 10, 12, int(rng.integers(2, 40)))
    blocked, starts, tasks = made
    n = len(starts)
    w = blocked.shape[1]
    cells = np.stack([starts % w, starts // w], 1)
    goal_of = tasks[:n].copy()
    k = n
    planner = LifelongPlanner(Grid(blocked), n, "omni", seed=seed, follow=follow)
    moves = np.array([(1, 0), (0, 1), (-1, 0), (0, -1), (0, 0)])
    reached = 0
    for _ in range(100):
        goals = np.stack([goal_of % w, goal_of // w], 1)
        actions, _ = planner.step(cells, np.zeros(n), goals, 1000.0)
        assert omni_errors(blocked, cells, actions, follow) == []
        cells = cells + moves[actions]
        at = np.flatnonzero(cells[:, 1] * w + cells[:, 0] == goal_of)
        for i in at:
            goal_of[i] = tasks[k % len(tasks)]
            k += 1
        reached += len(at)
    assert reached > 0


def test_a_spent_budget_answers_every_robot_waiting():
    blocked = np.zeros((8, 8), bool)
    cells = np.array([[0, 0], [1, 0], [2, 0]])
    goals = np.array([[7, 7], [6, 7], [5, 7]])
    planner = LifelongPlanner(Grid(blocked), 3, "rotation")
    actions, rep = planner.step(cells, np.zeros(3), goals, 0.0)
    assert rep.status == TIMED_OUT
    assert [ACTIONS[ROTATION][a] for a in actions] == ["W", "W", "W"]
    actions, rep = LifelongPlanner(Grid(blocked), 3, "omni").step(cells, np.zeros(3), goals,
                                                                  0.0)
    assert [ACTIONS[OMNI][a] for a in actions] == ["wait"] * 3


def test_robots_off_the_free_cells_are_refused():
    blocked = np.zeros((4, 4), bool)
    blocked[0, 1] = True
    planner = LifelongPlanner(Grid(blocked), 2, "rotation")
    with pytest.raises(ValueError, match="off the free cells"):
        planner.step(np.array([[0, 0], [1, 0]]), np.zeros(2), np.array([[3, 3], [2, 2]]),
                     100.0)


@pytest.mark.parametrize("seed", range(6))
def test_a_committed_window_is_kept_while_robots_follow_it_and_replanned_when_one_is_late(
        seed):
    """With a window of 3, the next steps answer the window's next joint actions while the
    robots do them; a robot that runs late (waits instead) makes the step plan again from
    where the robots are. Without following, every answer stays legal however late any
    robot runs (the LoRR simulator's rules check the actions the robots really did)."""
    rng = np.random.default_rng(300 + seed)
    made = random_instance(rng, 12, 12, int(rng.integers(4, 25)))
    blocked, starts, tasks = made
    n = len(starts)
    sim = Simulation(Instance("t", blocked, starts, tasks, 1, "roundrobin", "m"))
    planner = LifelongPlanner(Grid(blocked), n, "rotation", seed=seed, follow=False,
                              horizon=4, window=3)
    cols = blocked.shape[1]
    kept = replanned = 0
    for _ in range(150):
        cells = np.stack([sim.loc % cols, sim.loc // cols], 1)
        g = sim.goals()
        goals = np.stack([g % cols, g // cols], 1)
        promised = planner.committed[0].copy() if len(planner.committed) else None
        actions, rep = planner.step(cells, sim.head, goals, 40.0)
        if promised is not None and rep.rollouts == 0 and rep.status != TIMED_OUT:
            assert (actions == promised).all()
            kept += 1
        else:
            replanned += 1
        done = actions.copy()
        late = rng.random(n) < 0.1
        done[late] = 3                                     # W: these robots run late
        assert sim.check(done) is None, (sim.check(done), sim.t)
        sim.step(done)
    assert kept > 0 and replanned > 0 and sim.all_valid


@pytest.mark.parametrize("seed", range(3))
def test_robots_held_to_a_move_they_owe_keep_it_and_the_others_plan_around(seed):
    """A robot that ran late on a move still owes it (a VDA 5050 robot drives to its
    released node): the next step holds it to that move (``fixed``), the answer keeps it,
    and every joint action the robots really do stays legal by the LoRR simulator's rules,
    late robots included. With ``replan`` every step plans afresh."""
    rng = np.random.default_rng(500 + seed)
    blocked, starts, tasks = random_instance(rng, 12, 12, int(rng.integers(4, 25)))
    n = len(starts)
    sim = Simulation(Instance("t", blocked, starts, tasks, 1, "roundrobin", "m"))
    planner = LifelongPlanner(Grid(blocked), n, "rotation", seed=seed, follow=False,
                              horizon=4, window=3, replan=True)
    cols = blocked.shape[1]
    owed = np.full(n, -1)
    held = planned = 0
    for _ in range(150):
        cells = np.stack([sim.loc % cols, sim.loc // cols], 1)
        g = sim.goals()
        actions, rep = planner.step(cells, sim.head, np.stack([g % cols, g // cols], 1),
                                    40.0, fixed=owed)
        assert (actions[owed >= 0] == owed[owed >= 0]).all()
        held += int((owed >= 0).sum())
        planned += rep.rollouts > 0
        late = rng.random(n) < 0.2
        done = actions.copy()
        done[late] = 3                                     # W: these robots run late
        assert sim.check(done) is None, (sim.check(done), sim.t)
        sim.step(done)
        owed = np.where(late & (actions != 3), actions, -1)
    assert held > 50 and planned > 140 and sim.all_valid


def test_with_fixed_rollouts_and_a_step_seed_a_fresh_planner_answers_as_a_used_one():
    """A fleet session's step on any replica: every step planned afresh, its draws from
    the step's number and exactly ``rollouts`` rollouts compared, so a planner made at step
    t answers as the one that served the steps before (whatever the budget left over)."""
    rng = np.random.default_rng(7)
    blocked, starts, tasks = random_instance(rng, 14, 14, 30)
    n = len(starts)
    sim = Simulation(Instance("t", blocked, starts, tasks, 1, "roundrobin", "m"))

    def planner():
        return LifelongPlanner(Grid(blocked), n, "rotation", follow=False, horizon=5,
                               window=3, replan=True, rollouts=6)
    used = planner()
    cols = blocked.shape[1]
    for t in range(60):
        cells = np.stack([sim.loc % cols, sim.loc // cols], 1)
        g = sim.goals()
        goals = np.stack([g % cols, g // cols], 1)
        ages = np.full(n, float(t % 7))
        actions, rep = used.step(cells, sim.head, goals, 5000.0, ages=ages, seed=t)
        fresh, frep = planner().step(cells, sim.head, goals, 800.0 + t, ages=ages, seed=t)
        assert rep.rollouts == frep.rollouts == 6
        assert (actions == fresh).all(), t
        sim.step(actions)
    assert sim.all_valid and sim.finished > 0


def test_rollouts_that_push_robots_away_from_their_goals_still_count():
    """In a jam the best rollout may leave the robots farther from their goals (a score
    below 0): it is still a rollout, compared with the others, not a spent budget."""
    rng = np.random.default_rng(11)
    blocked, starts, tasks = random_instance(rng, 9, 9, 40)
    n = len(starts)
    sim = Simulation(Instance("t", blocked, starts, tasks, 1, "roundrobin", "m"))
    planner = LifelongPlanner(Grid(blocked), n, "rotation", follow=False, horizon=5,
                              window=3, replan=True, rollouts=4)
    cols = blocked.shape[1]
    tried = []
    for t in range(80):
        cells = np.stack([sim.loc % cols, sim.loc // cols], 1)
        g = sim.goals()
        actions, rep = planner.step(cells, sim.head, np.stack([g % cols, g // cols], 1),
                                    5000.0, seed=t)
        tried.append(rep.rollouts)
        sim.step(actions)
    assert tried == [4] * 80 and sim.all_valid


def rotation_errors(blocked, cells, heads, actions, follow=False):
    """Why a joint rotation action is illegal (empty: legal), and the robots' cells and
    headings after it; checked cell by cell. Without ``follow`` no robot enters a cell a
    robot stands on; with it, no two swap."""
    h, w = blocked.shape
    ahead = [(1, 0), (0, 1), (-1, 0), (0, -1)]
    nxt, new_heads, errors = [], [], []
    for i, ((x, y), hd, a) in enumerate(zip(cells.tolist(), heads.tolist(), actions)):
        if a == 0:
            x, y = x + ahead[hd][0], y + ahead[hd][1]
        hd = (hd + {1: 1, 2: 3}.get(a, 0)) % 4
        if not (0 <= x < w and 0 <= y < h) or blocked[y, x]:
            errors.append(f"robot {i} leaves the free cells")
        nxt.append((x, y))
        new_heads.append(hd)
    now = [tuple(c) for c in cells.tolist()]
    if len(set(nxt)) < len(nxt):
        errors.append("two robots end on one cell")
    for i, (a, b) in enumerate(zip(now, nxt)):
        if a != b and b in now and (not follow or nxt[now.index(b)] == a):
            errors.append(f"robot {i} moves into the cell of robot {now.index(b)}")
    return errors, np.array(nxt), np.array(new_heads)


def test_robots_that_may_not_follow_never_plan_a_cycle_of_moves():
    """Robots that may not follow one another cannot move round a cycle (each would enter
    the cell the next leaves): a step that planned one answered every robot in it waiting,
    and the next step planned it again. On this crowded map (12 robots, 17 free cells)
    that kept 10 of the 12 robots from their goals for good; every goal is reached now."""
    rng = np.random.default_rng(68)
    blocked = rng.random((4, 5)) < 0.15
    free = np.flatnonzero(~blocked.ravel())
    n = 12
    starts, ends = rng.choice(free, n, replace=False), rng.choice(free, n, replace=False)
    cells = np.stack([starts % 5, starts // 5], 1)
    goals = np.stack([ends % 5, ends // 5], 1)
    heads = rng.integers(0, 4, n)
    planner = LifelongPlanner(Grid(blocked), n, "rotation", follow=False)
    reached = 0
    for t in range(60):
        actions, _ = planner.step(cells, heads, goals, 1000.0, seed=t)
        errors, cells, heads = rotation_errors(blocked, cells, heads, actions.tolist())
        assert not errors, (t, errors)
        at = (goals[:, 0] >= 0) & (cells == goals).all(axis=1)
        reached += int(at.sum())
        goals[at] = -1
    assert reached == n


@pytest.mark.parametrize("follow", [False, True])
def test_a_robot_leaving_a_dead_end_goes_before_one_bound_into_it(follow):
    """B (the older errand) waits at the mouth of a one-cell pocket for the pocket, where A
    stands; A's only way out is B's cell. By age B would push A, which cannot move, and
    both would wait for good; A, leaving, goes first: B steps aside and both arrive."""
    blocked = np.array([[1, 1, 1, 1, 1],
                        [1, 0, 0, 0, 1],
                        [1, 1, 0, 1, 1],
                        [1, 1, 1, 1, 1]], bool)
    cells = np.array([[2, 2], [2, 1]])                     # A in the pocket, B at its mouth
    heads = np.array([3, 1])                               # facing each other
    goals = np.array([[1, 1], [2, 2]])
    planner = LifelongPlanner(Grid(blocked), 2, "rotation", follow=follow)
    arrived = [None, None]
    for t in range(30):
        ages = np.where(goals[:, 0] >= 0, [t, 100 + t], 0).astype(float)
        actions, _ = planner.step(cells, heads, goals, 1000.0, ages=ages, seed=t)
        errors, cells, heads = rotation_errors(blocked, cells, heads, actions.tolist(),
                                               follow)
        assert not errors, (t, errors)
        for i in range(2):
            if arrived[i] is None and (cells[i] == goals[i]).all():
                arrived[i], goals[i] = t, -1
    assert None not in arrived, arrived
