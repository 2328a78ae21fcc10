"""The map store on its own (no HTTP): compare-and-set between two replicas sharing one
data directory, pins that keep a version from pruning, and pruning that frees contents."""
import numpy as np
import pytest

from app.errors import MapVersionConflict
from app.store import MapStore
from app.store import versions as versions_module
from planner_core import Grid

MB = 1 << 20


def store(root, **kw) -> MapStore:
    return MapStore(root, [], 64 * MB, 1 << 20, 1000, 1 << 30, **kw)


def grid(n: int = 8, blocked=()) -> Grid:
    b = np.zeros((n, n), bool)
    for x, y in blocked:
        b[y, x] = True
    return Grid(b)


def blocked_cells(s: MapStore, ref: str) -> set[tuple[int, int]]:
    g, _ = s.resolve(ref)
    ys, xs = np.nonzero(g.blocked)
    return set(zip(xs.tolist(), ys.tolist()))


def racing(a: MapStore, b: MapStore, then) -> None:
    """Make ``a``'s next commit lose once: ``then(b)`` commits first."""
    commit = a.backend.commit
    state = {"raced": False}

    def commit_after_the_other(name, expected, version, zones):
        if not state["raced"]:
            state["raced"] = True
            then(b)
        return commit(name, expected, version, zones)
    a.backend.commit = commit_after_the_other


def test_an_edit_that_loses_the_race_is_applied_again_on_the_new_latest(tmp_path):
    a, b = store(tmp_path), store(tmp_path)                  # two replicas, one directory
    a.put_version("bay", grid())
    racing(a, b, lambda other: other.patch("bay", [{"op": "block",
                                                    "rect": {"x0": 0, "y0": 0, "x1": 0, "y1": 0}}]))
    info = a.patch("bay", [{"op": "block", "rect": {"x0": 7, "y0": 7, "x1": 7, "y1": 7}}])
    assert info["version"] == 3                             # b's edit is 2, a's lands on it
    assert blocked_cells(b, "bay") == {(0, 0), (7, 7)}       # neither edit was lost
    assert blocked_cells(b, "bay@2") == {(0, 0)}


def test_an_edit_with_if_version_that_loses_the_race_is_refused(tmp_path):
    a, b = store(tmp_path), store(tmp_path)
    a.put_version("bay", grid())
    racing(a, b, lambda other: other.put_version("bay", grid(blocked=[(1, 1)])))
    with pytest.raises(MapVersionConflict):
        a.patch("bay", [{"op": "block", "rect": {"x0": 7, "y0": 7, "x1": 7, "y1": 7}}],
                if_version=1)
    assert [v["version"] for v in a.versions("bay")] == [1, 2]
    assert blocked_cells(a, "bay") == {(1, 1)}              # the winner's version stands


def test_a_pinned_version_outlives_pruning_until_it_is_unpinned(tmp_path):
    s = store(tmp_path, keep_versions=2)
    s.put_version("bay", grid())
    with s.pinned("bay", ttl_s=60) as used:
        assert used == "bay@1"
        for k in range(4):
            s.put_version("bay", grid(blocked=[(k, 0)]))
        kept = [v["version"] for v in s.versions("bay")]
        assert kept == [1, 4, 5]                             # 1 pinned, the last two kept
        assert blocked_cells(s, "bay@1") == set()
    s.put_version("bay", grid(blocked=[(6, 6)]))
    assert [v["version"] for v in s.versions("bay")] == [5, 6]


def test_pruned_versions_free_their_contents(tmp_path, monkeypatch):
    monkeypatch.setattr(versions_module, "GRACE_S", -1.0)   # no grace period
    s = store(tmp_path, keep_versions=1)
    for k in range(6):
        s.put_version("bay", grid(64, blocked=[(k, 3)]))
        assert s.backend.usage()[0] == 1                    # one version's content at a time
    (v,) = s.versions("bay")
    assert v["version"] == 6
    assert s.backend.usage()[1] == s.backend.content_meta(v["content_id"])["bytes"]


def test_a_map_edited_all_day_never_fills_the_store(tmp_path, monkeypatch):
    monkeypatch.setattr(versions_module, "QUOTA_GRACE_S", -1.0)   # (no writer in flight)
    s = MapStore(tmp_path, [], 64 * MB, 1 << 20, 6, 1 << 30, keep_versions=2)
    s.put_version("bay", grid(16))
    for k in range(40):                   # far more versions than the store holds maps
        s.patch("bay", [{"op": "block", "rect": {"x0": k % 16, "y0": k // 16,
                                                  "x1": k % 16, "y1": k // 16}}])
    assert [v["version"] for v in s.versions("bay")] == [40, 41]
    assert s.backend.usage()[0] <= 6


def test_an_evicted_map_is_freed_at_once_not_by_the_collector():
    import gc
    import weakref

    from app.store.grids import GridCache
    cache = GridCache(1)                                   # holds one map at a time
    g = Grid(np.zeros((64, 64), bool))
    g.search_grid().moves(8, False)                        # a search grid, grown once
    gone = weakref.ref(g)
    gc.disable()
    try:
        cache.remember("a", g)
        del g
        cache.remember("b", Grid(np.zeros((8, 8), bool)))  # evicts "a"
        assert gone() is None                              # no cycle kept it
    finally:
        gc.enable()
