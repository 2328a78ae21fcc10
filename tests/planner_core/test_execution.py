"""Execution by dependencies: robots whose actions take several ticks and who run late at
random, checked by a simulator written here from the LoRR 2026 kit's rules (a moving robot
holds the cell it leaves and the one it enters until the move ends; no two robots may
hold one cell), and a checker that catches a robot let go early."""
import numpy as np
import pytest

from planner_core import Grid
from planner_core.fleet.execution import DependencyExecutor
from planner_core.fleet.graph import fleet_grid
from planner_core.fleet.lifelong import LifelongPlanner
from planner_core.fleet.models import C, F, R, W
from tests.helpers.grids import random_grid

STEP = {0: (1, 0), 1: (0, 1), 2: (-1, 0), 3: (0, -1)}     # heading -> (dx, dy)
TICKS_PER_ACTION = 3


def simulate(seed, *, follow, ticks=400, robots=24, side=14, p_delay=0.05, max_delay=10,
             early=None):
    """Robots on a random map planned every 10 ticks (a window of 4 joint actions, from
    the executor's prediction) and moved tick by tick: an action takes 3 ticks, a robot
    is held for 1 to ``max_delay`` ticks with chance ``p_delay`` a tick, and it acts when
    the executor says GO (or ``early`` says so). Returns (overlaps, moves, errands)."""
    rng = np.random.default_rng(seed)
    blocked = random_grid(rng, side, side, 0.15)
    fg = fleet_grid(Grid(blocked))
    xy = np.stack([fg.cells % fg.width, fg.cells // fg.width], 1)
    start = rng.choice(fg.size, robots, replace=False)
    cell = [tuple(xy[v]) for v in start]                 # the simulator's own state
    head = rng.integers(0, 4, robots)
    goal = rng.choice(fg.size, robots)
    planner = LifelongPlanner(fg, robots, "rotation", horizon=4, window=4, rollouts=1,
                              replan=True, follow=follow, seed=seed)
    ex = DependencyExecutor(fg.nbrs, start, head, window=4)
    counter = np.zeros(robots, int)
    delay = np.zeros(robots, int)
    finished = np.zeros(robots, int)
    overlaps = moves = errands = 0
    for t in range(ticks):
        if t % 10 == 0:
            pv, ph = ex.predicted
            first, _ = planner.step(xy[pv], ph, xy[goal], 5000.0)
            ex.adopt(np.concatenate([first[None], planner.committed]))
        if early is not None and overlaps:
            break                       # a robot let go early is caught: enough
        try:
            go = ex.tick(finished)
        except ValueError:              # a robot finished an action it was not given:
            assert early is not None    # only one let go early can
            break
        if early is not None:
            go = early(go, rng)
        finished[:] = 0
        delay[delay > 0] -= 1
        late = (delay == 0) & (rng.random(robots) < p_delay)
        delay[late] = rng.integers(1, max_delay + 1, late.sum())
        for i in range(robots):
            staged = ex.actions(i)
            if not go[i] or delay[i] > 0 or len(staged) == 0:
                continue
            counter[i] += 1
            if counter[i] < TICKS_PER_ACTION:
                continue
            counter[i] = 0
            a = staged[0]
            if a == F:
                dx, dy = STEP[int(head[i])]
                cell[i] = (cell[i][0] + dx, cell[i][1] + dy)
                assert not blocked[cell[i][1], cell[i][0]]
                moves += 1
            elif a in (R, C):
                head[i] = (head[i] + (1 if a == R else 3)) % 4
            finished[i] = 1
            v = fg.vertex_of(*cell[i])
            if v == goal[i]:
                errands += 1
                goal[i] = rng.integers(fg.size)
        held = {}
        for i in range(robots):
            cells = [cell[i]]
            staged = ex.actions(i)
            if counter[i] > 0 and len(staged) and staged[0] == F:
                dx, dy = STEP[int(head[i])]
                cells.append((cell[i][0] + dx, cell[i][1] + dy))
            for c in cells:
                overlaps += c in held
                held[c] = i
    return overlaps, moves, errands


@pytest.mark.parametrize("follow", [False, True])
@pytest.mark.parametrize("seed", range(3))
def test_no_two_robots_ever_hold_one_cell_under_random_delays(seed, follow):
    overlaps, moves, errands = simulate(seed, follow=follow)
    assert overlaps == 0
    assert moves > 200 and errands > 5        # and they get somewhere


def test_the_checker_catches_robots_let_go_early():
    early = lambda go, rng: go | (rng.random(len(go)) < 0.5)    # noqa: E731
    overlaps = sum(simulate(seed, follow=True, early=early)[0] for seed in range(3))
    assert overlaps > 0


def corridor(n):
    """A free row of ``n`` cells: its graph, and its vertices by x."""
    fg = fleet_grid(Grid(np.zeros((1, n), bool)))
    return fg, np.array([fg.vertex_of(x, 0) for x in range(n)])


def test_a_follower_starts_when_the_robot_ahead_has_left():
    fg, v = corridor(5)
    ex = DependencyExecutor(fg.nbrs, [v[1], v[0]], [0, 0], window=2)
    kept = ex.adopt(np.array([[F, F], [F, F]]))       # both forward twice, B behind A
    assert kept.tolist() == [2, 1]                    # B's second move is past the window
    assert ex.predicted[0].tolist() == [v[3], v[1]]
    assert ex.tick().tolist() == [True, False]        # B waits for A to leave v[1]
    assert ex.tick([1, 0]).tolist() == [True, True]
    assert ex.tick([1, 1]).tolist() == [False, False]  # all done: nothing staged
    assert ex.pos.tolist() == [v[3], v[1]]


def test_staged_actions_stay_a_prefix_of_the_old_and_the_plan():
    fg, v = corridor(6)
    ex = DependencyExecutor(fg.nbrs, [v[0]], [0], window=3)
    ex.adopt(np.array([[F], [W], [R]]))
    assert ex.actions(0).tolist() == [F, R]           # waits are not staged
    ex.tick([1])
    ex.adopt(np.array([[C], [F], [F]]))               # from the prediction (v1, south)
    assert ex.actions(0).tolist() == [R, C, F]


def test_a_rotating_cycle_is_never_started():
    fg = fleet_grid(Grid(np.zeros((2, 2), bool)))
    cells = [(0, 0), (1, 0), (1, 1), (0, 1)]          # each faces the next cell
    ex = DependencyExecutor(fg.nbrs, [fg.vertex_of(*c) for c in cells], [0, 1, 2, 3],
                            window=4)
    assert ex.adopt(np.full((1, 4), F)).tolist() == [0, 0, 0, 0]
    assert not ex.tick().any()


def test_a_robot_cannot_finish_what_it_was_not_given():
    fg, v = corridor(3)
    ex = DependencyExecutor(fg.nbrs, [v[0]], [0], window=2)
    ex.adopt(np.array([[F]]))
    with pytest.raises(ValueError, match="finished 2 actions of 1"):
        ex.tick([2])
    with pytest.raises(ValueError, match="2 finished counts for 1 robots"):
        ex.tick([0, 0])
