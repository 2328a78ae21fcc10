"""Workspaces: search state that needs no clearing between searches, and the bounded pool."""
import numpy as np

from planner_core import Grid, plan
from planner_core.search import workspace
from planner_core.search.workspace import Workspace, WorkspacePool


def test_a_new_generation_forgets_the_last_search():
    ws = Workspace(100)
    gen = ws.next_generation()
    ws.mark[[3, 5]] = gen + 1                 # closed in this search
    assert ws.expanded_mask().sum() == 2
    ws.next_generation()
    assert ws.expanded_mask().sum() == 0             # nothing cleared, nothing left over


def test_generation_wraps_by_clearing_once():
    ws = Workspace(10)
    ws.gen = workspace._GEN_LIMIT - 1
    ws.mark[:] = 123
    gen = ws.next_generation()
    assert gen == 1 and not ws.mark.any()


def test_bytes_are_counted_as_arrays_grow():
    ws = Workspace(1000)
    before = ws.nbytes
    assert before >= 1000 * 16                # g, mark, parent: 16 bytes a cell
    ws.grow_heap()
    ws.grow_stack()
    _ = ws.radix
    ws.grow_radix()
    assert ws.nbytes > before


def test_pool_reuses_and_respects_its_limit():
    pool = WorkspacePool(limit=Workspace(64).nbytes + 1)
    with pool.take(64) as a:
        pass
    with pool.take(64) as b:
        assert b is a                         # handed back and reused
    with pool.take(64) as c, pool.take(64) as d:
        assert c is not d                     # one search at a time per workspace
    assert pool.held <= pool.limit


def test_many_searches_on_one_grid_leave_no_state_behind():
    rng = np.random.default_rng(3)
    blocked = rng.random((30, 30)) < 0.2
    blocked[0, 0] = blocked[29, 29] = False
    g = Grid(blocked)
    first = [plan(g, (0, 0), (29, 29), a).grid_path for a in ("astar", "jps", "dijkstra")]
    for _ in range(3):
        assert [plan(g, (0, 0), (29, 29), a).grid_path for a in ("astar", "jps", "dijkstra")] == first
