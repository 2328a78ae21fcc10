"""Line of sight against an exact rational reference."""
import numpy as np
import pytest

from planner_core import Grid, PlanningError, plan
from planner_core.smoothing import visible
from tests.helpers.grids import free_cells, random_grid
from tests.helpers.oracle import segment_clear, segment_clearance_brute


def test_line_of_sight_matches_exact_reference():
    rng = np.random.default_rng(1)
    for _ in range(40):
        blocked = random_grid(rng, 12, 12, 0.25)
        grid = Grid(blocked)
        sg = grid.search_grid()
        cells = free_cells(blocked, rng, 12)
        for a in cells:
            for b in cells:
                for cc in (False, True):
                    assert visible(sg, a, b, cc) == segment_clear(blocked, a, b, cc), (a, b, cc)


def test_line_of_sight_never_squeezes_between_diagonal_blocks():
    blocked = np.array([[0, 1], [1, 0]], bool)
    sg = Grid(blocked).search_grid()
    assert not visible(sg, (0, 0), (1, 1), False)
    assert visible(sg, (0, 0), (1, 1), True)
    # and smoothing keeps to the movement model: no diagonal through the gap
    with pytest.raises(PlanningError) as e:
        plan(Grid(blocked), (0, 0), (1, 1), "adaptive_astar")
    assert e.value.code == "NO_VALID_PATH"


@pytest.mark.parametrize("radius", [0.4, 1.0, 1.7, 3.2])
def test_clearance_checked_only_near_obstacles_equals_the_full_test(radius):
    """visible() tests segments exactly only where they cross the margin of radius + √2/2,
    against the obstacles beside free cells; the answer must be that of the exact test
    along the whole segment, and agree with densely sampled clearance (brute force over
    every obstacle) wherever that is clear of the radius by more than the sampling error."""
    from planner_core.search.line_of_sight import line_of_sight, segment_clear_of
    rng = np.random.default_rng(int(radius * 10))
    checked = decided = 0
    for _ in range(12):
        blocked = random_grid(rng, 24, 24, 0.08)
        sg = Grid(blocked).search_grid(inflation_radius=radius)
        edges = sg.clearance_edges()
        free = [c for c in free_cells(blocked, rng, 40) if not sg.blocked[sg.index(*c)]]
        for a in free:
            for b in free:
                ia, ib = sg.index(*a), sg.index(*b)
                los = bool(line_of_sight(sg.blocked, sg.stride, ia, ib, False))
                full = los and bool(segment_clear_of(edges, sg.stride, ia, ib, radius))
                got = visible(sg, a, b, False)
                assert got == full, (a, b)
                checked += full
                if los and (a < b) and rng.random() < 0.3:
                    sampled = segment_clearance_brute(blocked, a, b)
                    if abs(sampled - radius) > 0.05:
                        assert got == (sampled > radius), (a, b, sampled)
                        decided += 1
    assert checked > 20 and decided > 2
