"""The fleet layer's shared primitives against plain-Python references: the hash table
(with deletions and as a multimap), the collision rules of one step (vertex, swap,
rotation), and the distance tables against scipy's shortest paths."""
import numpy as np
import pytest
from numba import njit
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from planner_core import Grid
from planner_core.fleet import conflicts, hashtable as ht
from planner_core.fleet.goal_tables import GoalTables
from planner_core.fleet.graph import distance_tables, fleet_grid


@njit(cache=False)
def _ops(keys, values, used, ops):
    out = np.empty(ops.shape[0], np.int64)
    for k in range(ops.shape[0]):
        kind, key, value = ops[k, 0], ops[k, 1], ops[k, 2]
        if kind == 0:
            ht.put(keys, values, used, key, value)
        elif kind == 1:
            ht.delete(keys, values, key)
        out[k] = ht.get(keys, values, key)
    return out


def test_the_hash_table_is_a_dict_through_puts_and_deletions():
    rng = np.random.default_rng(0)
    keys = np.full(ht.size_for(600), ht.EMPTY, np.int64)
    values = np.full(keys.shape[0], -1, np.int64)
    used = np.zeros(1, np.int64)
    ops = np.stack([rng.integers(0, 2, 5000), rng.integers(0, 400, 5000) * 1024 + 7,
                    rng.integers(0, 10 ** 6, 5000)], axis=1)
    got = _ops(keys, values, used, ops)
    ref, expect = {}, []
    for kind, key, value in ops.tolist():
        if kind == 0:
            ref[key] = value
        else:
            ref.pop(key, None)
        expect.append(ref.get(key, -1))
    assert got.tolist() == expect
    members = ht.key_set(list(ref))
    assert all(ht.contains(members, k) for k in ref)
    assert not any(ht.contains(members, k) for k in range(3, 400 * 1024, 1024))


@njit(cache=False)
def _multimap(keys, values, items, key):
    for k in range(items.shape[0]):
        s = ht.first(keys, items[k, 0])
        while s >= 0:
            s = ht.following(keys, items[k, 0], s)
        keys[-s - 2] = items[k, 0]
        values[-s - 2] = items[k, 1]
    out = []
    s = ht.first(keys, key)
    while s >= 0:
        out.append(values[s])
        s = ht.following(keys, key, s)
    return out


def test_the_multimap_keeps_every_value_of_a_key():
    items = np.array([[5, 1], [1029, 2], [5, 3], [6, 4], [5, 5]], np.int64)  # 5, 1029 share a slot
    keys = np.full(1024, ht.EMPTY, np.int64)
    assert sorted(_multimap(keys, np.full(1024, -1, np.int64), items, 5)) == [1, 3, 5]


def reference_conflicts(col, nxt):
    """Vertex, swap and rotation conflicts of one step, by brute force."""
    n = len(col)
    vertex = {(a, b) for a in range(n) for b in range(a + 1, n) if col[a] == col[b]}
    swap = {(a, b) for a in range(n) for b in range(a + 1, n)
            if col[a] != nxt[a] and nxt[a] == col[b] and nxt[b] == col[a]}
    at = {v: a for a, v in enumerate(col)}
    cycles = set()
    for s in range(n):
        chain, x = [], s
        while x is not None and nxt[x] != col[x] and x not in chain:
            chain.append(x)
            x = at.get(nxt[x])
        if x is not None and x in chain and len(chain) - chain.index(x) > 2:
            c = chain[chain.index(x):]
            cycles.add(frozenset(c))
    return vertex, swap, cycles


@pytest.mark.parametrize("seed", range(40))
def test_one_steps_conflicts_are_every_vertex_swap_and_rotation(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 12))
    cells = n + int(rng.integers(0, 6))
    col = rng.choice(cells, n, replace=bool(seed % 3 == 0)).astype(np.int64)
    nxt = np.where(rng.random(n) < 0.7, rng.permutation(col), col).astype(np.int64)
    rows, robots = conflicts.step_conflicts(col, nxt)
    vertex, swap, cycles = reference_conflicts(col.tolist(), nxt.tolist())
    got_vertex = {tuple(sorted((a, b))) for k, a, b in rows.tolist() if k == conflicts.VERTEX}
    got_swap = {(a, b) for k, a, b in rows.tolist() if k == conflicts.SWAP}
    got_cycles = {frozenset(robots[a:a + b].tolist())
                  for k, a, b in rows.tolist() if k == conflicts.ROTATION}
    # a shared vertex is reported for robots next to each other in vertex order: every
    # robot in a shared vertex appears, and every reported pair shares one
    assert got_vertex <= vertex and {r for p in vertex for r in p} == {r for p in got_vertex for r in p}
    if len(set(col.tolist())) == n:                   # no shared vertex: exact
        assert got_swap == swap and got_cycles == cycles
        state = np.zeros(n, np.int64)
        occ = np.full(cells, -1, np.int64)
        occ[col] = np.arange(n)
        assert conflicts.has_rotation(col, nxt, occ, state, np.empty(n, np.int64)) == \
            bool(swap or cycles)
        assert not state.any()


def _bfs_oracle(fg, goals):
    """scipy's step distances from ``goals`` on the fleet's graph."""
    rows, cols = np.nonzero(fg.nbrs >= 0)
    graph = csr_matrix((np.ones(len(rows)), (rows, fg.nbrs[rows, cols])),
                       shape=(fg.size, fg.size))
    return shortest_path(graph, unweighted=True, indices=goals)


def test_the_distance_tables_are_scipys_shortest_paths(movingai_dir):
    from planner_core.formats import load_map_file
    fg = fleet_grid(load_map_file(movingai_dir / "room-64-64-8.map"))
    goals = np.random.default_rng(1).choice(fg.size, 12, replace=False)
    want = _bfs_oracle(fg, goals)
    got, unreachable = distance_tables(fg, goals)
    want = np.where(np.isfinite(want), want, unreachable).astype(np.int64)
    assert got.dtype == np.uint16 and (got == want).all()


def test_tables_of_more_than_65535_cells_are_uint16_while_their_paths_are_short():
    fg = fleet_grid(Grid(np.zeros((260, 260), bool)))         # 67,600 cells, paths < 520
    goals = np.array([0, fg.size // 2, fg.size - 1])
    got, unreachable = distance_tables(fg, goals)
    assert fg.size > 65535 and got.dtype == np.uint16
    assert (got == _bfs_oracle(fg, goals)).all()


def test_a_path_of_more_than_65535_moves_makes_the_tables_int32():
    b = np.zeros((259, 512), bool)          # a corridor winding down 130 rows: 66,688 moves
    b[1::4, :-1] = True
    b[3::4, 1:] = True
    fg = fleet_grid(Grid(b))
    goals = np.array([fg.vertex_of(0, 0)])
    got, unreachable = distance_tables(fg, goals)
    want = _bfs_oracle(fg, goals)
    assert got.dtype == np.int32 and want.max() > 65535 and (got == want).all()


@pytest.mark.parametrize("threads", [1, 2])
def test_tables_not_built_by_the_deadline_give_their_slots_back(threads):
    fg = fleet_grid(Grid(np.zeros((20, 20), bool)))
    tables = GoalTables(fg.nbrs, 3, max_bytes=3 * 2 * fg.size, threads=threads)
    goals = np.array([0, 57, 399])
    assert tables.capacity == 3
    assert (tables.slots(goals, deadline=1e-9) == -1).all() and tables.built == 0
    slots = tables.slots(goals)                   # the three slots again, all built
    assert sorted(slots) == [0, 1, 2] and tables.built == 3
    assert (tables.slab[slots] == _bfs_oracle(fg, goals)).all()


def test_a_blocked_pocket_is_unreachable_in_the_tables():
    b = np.zeros((5, 5), bool)
    b[:, 2] = True
    fg = fleet_grid(Grid(b))
    d, unreachable = distance_tables(fg, np.array([fg.vertex_of(0, 0)]))
    assert d[0, fg.vertex_of(4, 4)] == unreachable and d[0, fg.vertex_of(1, 4)] == 5
