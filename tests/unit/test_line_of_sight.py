"""Line of sight against an exact rational reference."""
import numpy as np
import pytest

from planner_core import Grid, PlanningError, plan
from planner_core.smoothing import visible
from tests.helpers.grids import free_cells, random_grid
from tests.helpers.oracle import segment_clear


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
