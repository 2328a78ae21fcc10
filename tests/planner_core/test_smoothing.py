"""Redundant point deletion and lossless path compression, against the exact line-of-sight
reference."""
import numpy as np
import pytest

from planner_core import Grid, PlanningError, plan
from planner_core.metrics import path_length, turning_points
from tests.helpers.grids import free_cells, random_grid
from tests.helpers.oracle import distances, segment_clear


@pytest.mark.parametrize("cc", [False, True], ids=["no-cut", "cut"])
def test_deletion_keeps_ends_keeps_order_and_every_segment_clear(cc):
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(20):
        blocked = random_grid(rng, 25, 25, 0.25)
        g = Grid(blocked)
        s, t = free_cells(blocked, rng, 2)
        try:
            r = plan(g, s, t, "astar", smoothing="redundant_point_deletion", corner_cutting=cc)
        except PlanningError as e:          # only where the oracle finds no path either
            assert e.code == "NO_VALID_PATH"
            assert np.isinf(distances(blocked, s, 8, cc)[t[1], t[0]])
            continue
        checked += 1
        path, cells = r.path, r.grid_path
        assert path[0] == cells[0] and path[-1] == cells[-1]
        idx = [cells.index(p) for p in path]
        assert idx == sorted(idx)                       # a subsequence, in order
        for a, b in zip(path, path[1:]):
            assert segment_clear(blocked, a, b, cc), (a, b)
        assert r.metrics.length <= r.metrics.grid_path_length + 1e-9
        again = plan(g, s, t, "astar", smoothing="redundant_point_deletion", corner_cutting=cc)
        assert again.path == path                        # deterministic
    assert checked >= 10, checked


def test_turning_points_are_lossless():
    rng = np.random.default_rng(12)
    checked = 0
    for _ in range(20):
        blocked = random_grid(rng, 30, 30, 0.2)
        s, t = free_cells(blocked, rng, 2)
        try:
            r = plan(Grid(blocked), s, t, "astar")
        except PlanningError as e:          # only where the oracle finds no path either
            assert e.code == "NO_VALID_PATH"
            assert np.isinf(distances(blocked, s)[t[1], t[0]])
            continue
        checked += 1
        xy = r.path_xy
        corners = turning_points(xy)
        # expanding each run back gives the cell path
        cells = [tuple(corners[0])]
        for a, b in zip(corners, corners[1:]):
            step = np.sign(b - a)
            p = a.copy()
            while (p != b).any():
                p = p + step
                cells.append(tuple(p))
        assert cells == [tuple(p) for p in xy]
        assert path_length(corners) == pytest.approx(path_length(xy))
    assert checked >= 10, checked
