"""The cost matrix against scipy's Dijkstra."""
import math

import numpy as np
import pytest

from planner_core import Grid, PlanningError
from tests.helpers.grids import free_cells, random_grid
from tests.helpers.oracle import distances


def err(fn, *a, **kw):
    with pytest.raises(PlanningError) as e:
        fn(*a, **kw)
    return e.value


# ------------------------------------------------------------------------------ costs
def random_costs(rng, shape):
    return np.where(rng.random(shape) < 0.3, rng.uniform(1, 6, shape), 1.0)


# ------------------------------------------------------------------------------ cost matrix
def test_cost_matrix_against_oracle():
    from planner_core.cost_matrix import cost_matrix
    rng = np.random.default_rng(23)
    blocked = random_grid(rng, 30, 40, 0.25)
    cost = random_costs(rng, blocked.shape)
    for grid, c in ((Grid(blocked), None), (Grid(blocked, cost=cost), cost)):
        sources = free_cells(blocked, rng, 5)
        targets = free_cells(blocked, rng, 7) + [sources[0]]
        m = cost_matrix(grid, sources, targets)
        for i, s in enumerate(sources):
            dist = distances(blocked, s, cost=c)
            for j, t in enumerate(targets):
                want = dist[t[1], t[0]]
                assert (m.costs[i][j] is None) == math.isinf(want)
                if m.costs[i][j] is not None:
                    assert m.costs[i][j] == pytest.approx(want)
    m = cost_matrix(Grid(blocked), [(0, 0), (99, 0)], [(1, 1)])      # tolerant
    e = m.source_errors[1]
    assert e.code == "START_OUTSIDE_MAP" and e.details["index"] == 1
    assert m.costs[1] == [None] and m.reasons[1] == ["source_outside"]
    assert err(cost_matrix, Grid(blocked), [(0, 0)], [(1, 1)], heuristic="octile").code == "INVALID_REQUEST"
