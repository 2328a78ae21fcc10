"""The fleet layer's one PIBT (:mod:`planner_core.fleet.pibt`), as the lifelong planner
calls it: every step it answers obeys the conflict rules (checked by brute force, sharing
no code with it), its candidate scorer charges the rotation model's turns, a cycle of
robots rotates only where following is allowed, and it stops at its deadline."""
import numpy as np
import pytest

from planner_core import Grid
from planner_core.fleet.graph import distance_tables, fleet_grid
from planner_core.fleet.models import OMNI, ROTATION
from planner_core.fleet.pibt import NONE, Ranking, fill, workspace
from planner_core.fleet.rng import seed_state
from planner_core.fleet.scatter import none
from tests.helpers.grids import random_grid
from tests.planner_core.test_fleet_primitives import reference_conflicts


def _ranking(fg, goals, model, head):
    table, unreachable = distance_tables(fg, goals)
    return Ranking(table, np.arange(len(goals)), int(unreachable), model,
                   np.asarray(head, np.int64), none())


def _step(fg, pos, rank, seed, no_cycles, order=None):
    n = len(pos)
    q_to = np.full(n, NONE, np.int64)
    order = np.arange(n) if order is None else order
    ok = fill(pos, q_to, order, fg.nbrs, rank, workspace(n, fg.size), seed_state(seed),
              no_cycles, 0.0)
    return ok, q_to


@pytest.mark.parametrize("no_cycles", [True, False])
@pytest.mark.parametrize("seed", range(10))
def test_every_step_obeys_the_rules_and_the_first_robot_takes_a_nearest_cell(
        seed, no_cycles):
    rng = np.random.default_rng(seed)
    blocked = random_grid(rng, 9, 11, 0.2)
    fg = fleet_grid(Grid(blocked))
    n = int(rng.integers(2, min(40, fg.size - 1)))
    pos = rng.choice(fg.size, n, replace=False).astype(np.int64)
    goals = rng.choice(fg.size, n).astype(np.int64)
    model = ROTATION if seed % 2 else OMNI
    rank = _ranking(fg, goals, model, rng.integers(0, 4, n))
    order = rng.permutation(n)
    ok, q_to = _step(fg, pos, rank, seed, no_cycles, order)
    assert ok
    for i in range(n):
        assert q_to[i] == pos[i] or q_to[i] in fg.nbrs[pos[i]].tolist()
    vertex, swap, cycles = reference_conflicts(pos.tolist(), q_to.tolist())
    assert not vertex and not swap
    assert not (no_cycles and cycles)
    first = order[0]              # with a free cell among its nearest: on one of those
    table = rank.table[first]
    best = min((table[u] for u in fg.nbrs[pos[first]] if u >= 0), default=None)
    free = [u for u in fg.nbrs[pos[first]] if u >= 0 and table[u] == best and u not in pos]
    if model == OMNI and free and best < table[pos[first]]:
        assert table[q_to[first]] == best


def test_the_scorer_charges_the_turns_to_face_a_cell():
    """Two equally short ways on: the robot takes the one it faces, every time. Without
    the turn costs (omni) it takes each about half the time."""
    fg = fleet_grid(Grid(np.zeros((5, 5), bool)))
    start, goal = fg.vertex_of(0, 0), fg.vertex_of(2, 2)    # goal two east, two south
    east, south = fg.vertex_of(1, 0), fg.vertex_of(0, 1)
    pos = np.array([start], np.int64)
    for heading, ahead in ((0, east), (1, south)):
        rank = _ranking(fg, np.array([goal]), ROTATION, [heading])
        assert {int(_step(fg, pos, rank, s, True)[1][0]) for s in range(40)} == {ahead}
    rank = _ranking(fg, np.array([goal]), OMNI, [0])
    assert {int(_step(fg, pos, rank, s, True)[1][0]) for s in range(40)} == {east, south}


def test_a_cycle_of_robots_rotates_only_where_they_may_follow():
    """Four robots on a 2 × 2 block, each bound for the next one's cell."""
    blocked = np.ones((4, 4), bool)
    blocked[1:3, 1:3] = False
    fg = fleet_grid(Grid(blocked))
    ring = [fg.vertex_of(1, 1), fg.vertex_of(2, 1), fg.vertex_of(2, 2), fg.vertex_of(1, 2)]
    pos = np.array(ring, np.int64)
    goals = np.array(ring[1:] + ring[:1], np.int64)
    rank = _ranking(fg, goals, OMNI, [0] * 4)
    _, q_to = _step(fg, pos, rank, 0, False)
    assert q_to.tolist() == goals.tolist()                   # all four rotate
    _, q_to = _step(fg, pos, rank, 0, True)
    vertex, swap, cycles = reference_conflicts(pos.tolist(), q_to.tolist())
    assert not vertex and not swap and not cycles and (q_to != goals).any()


def test_a_robot_without_a_goal_stays_and_a_passed_deadline_stops_the_step():
    fg = fleet_grid(Grid(np.zeros((4, 4), bool)))
    pos = np.array([fg.vertex_of(1, 1)], np.int64)
    table, unreachable = distance_tables(fg, pos)
    rank = Ranking(table, np.array([-1]), int(unreachable), OMNI, np.zeros(1, np.int64),
                   none())
    assert _step(fg, pos, rank, 0, True)[1].tolist() == pos.tolist()
    q_to = np.full(1, NONE, np.int64)
    assert not fill(pos, q_to, np.arange(1), fg.nbrs, rank, workspace(1, fg.size),
                    seed_state(0), True, 1e-9)
    assert q_to[0] == NONE
