"""Live map edits: regions cover the cells whose centres they hold (checked here cell by
cell, and as a property over random shapes), and an edited grid's patched search arrays
equal arrays built from scratch."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner_core import Grid, PlanningError, edits, plan
from planner_core.edits import apply_operations, parse_operations
from planner_core.errors import InvalidRequest

MODELS = [(8, False), (8, True), (4, False)]


def _grid(rng, h=40, w=50):
    blocked = rng.random((h, w)) < 0.15
    unknown = ~blocked & (rng.random((h, w)) < 0.05)
    cost = np.where(rng.random((h, w)) < 0.1, 2.5, 1.0)
    return Grid(blocked, unknown=unknown, cost=cost, resolution=0.1, origin=(3.0, -1.0),
                yaw=0.6)


def test_rect_circle_polygon_in_cells():
    g = Grid(np.zeros((20, 30), bool))
    e = apply_operations(g, parse_operations([
        {"op": "block", "rect": {"x0": 12, "y0": 3, "x1": 2, "y1": 5}},
        {"op": "block", "circle": {"x": 20, "y": 10, "r": 3}},
        {"op": "unknown", "polygon": [[5, 10], [9, 10], [9, 16]]},
        {"op": "cost", "value": 3.0, "rect": {"x0": 0, "y0": 19, "x1": 29, "y1": 19}},
    ]))
    want = np.zeros((20, 30), bool)
    want[3:6, 2:13] = True                                  # both corners included
    ys, xs = np.mgrid[0:20, 0:30]
    want |= (xs - 20) ** 2 + (ys - 10) ** 2 <= 9
    assert np.array_equal(e.blocked, want)
    tri = (ys >= 10) & (xs <= 9) & (ys - 10 <= (xs - 5) * 6 / 4 + 1e-9)
    assert np.array_equal(e.unknown, tri)
    assert np.array_equal(e.cost == 3.0, ys == 19) and g.blocked.sum() == 0


def test_shapes_in_metres_follow_the_map_frame():
    g = Grid(np.zeros((30, 40), bool), resolution=0.5, origin=(10.0, 20.0), yaw=0.5)
    cx, cy = g.cell_to_world(15, 12)
    e = apply_operations(g, parse_operations([
        {"op": "block", "circle": {"x": cx, "y": cy, "r": 2.0}}]), frame="map")
    for y in range(30):
        for x in range(40):
            wx, wy = g.cell_to_world(x, y)
            assert e.blocked[y, x] == (math.hypot(wx - cx, wy - cy) <= 2.0 + 1e-9), (x, y)
    # a rectangle in metres on a rotated map is a rotated region of cells
    e = apply_operations(g, parse_operations([
        {"op": "block", "rect": {"x0": cx - 1, "y0": cy - 3, "x1": cx + 1, "y1": cy + 3}}]),
        frame="map")
    for y in range(30):
        for x in range(40):
            wx, wy = g.cell_to_world(x, y)
            inside = cx - 1 - 1e-9 <= wx <= cx + 1 + 1e-9 and cy - 3 - 1e-9 <= wy <= cy + 3 + 1e-9
            assert e.blocked[y, x] == inside, (x, y)


@pytest.mark.parametrize("radius", [0.0, 1.5, 3.0])
def test_patched_search_arrays_equal_fresh_ones(radius):
    rng = np.random.default_rng(int(radius * 10))
    for _ in range(6):
        g = _grid(rng)
        for allow in (False, True):
            sg = g.search_grid(allow_unknown=allow, unknown_cost=2.0 if allow else 1.0,
                               inflation_radius=radius)
            for c, cc in MODELS:
                sg.moves(c, cc)
        ops = []
        for _ in range(int(rng.integers(1, 4))):
            x, y = int(rng.integers(0, 50)), int(rng.integers(0, 40))
            op = str(rng.choice(["block", "clear", "unknown", "cost"]))
            o = {"op": op, "rect": {"x0": x, "y0": y, "x1": min(49, x + int(rng.integers(0, 5))),
                                    "y1": min(39, y + int(rng.integers(0, 5)))}}
            if op == "cost":
                o["value"] = 1.75
            ops.append(o)
        e = apply_operations(g, parse_operations(ops))
        fresh = Grid(e.blocked, unknown=e.unknown, cost=e.cost, resolution=e.resolution,
                     origin=e.origin, yaw=e.yaw)
        for allow in (False, True):
            kw = dict(allow_unknown=allow, unknown_cost=2.0 if allow else 1.0,
                      inflation_radius=radius)
            a, b = e.search_grid(**kw), fresh.search_grid(**kw)
            assert np.array_equal(a.blocked, b.blocked)
            assert np.array_equal(a.obstacles, b.obstacles)
            assert np.array_equal(a.cost, b.cost)
            for c, cc in MODELS:
                assert np.array_equal(a.moves(c, cc), b.moves(c, cc)), (c, cc)
        # and the plans agree
        free = np.argwhere(~fresh.impassable())
        s, t = free[0], free[-1]
        for algo in ("astar", "jps", "jps_plus"):
            try:
                p1 = plan(e, (int(s[1]), int(s[0])), (int(t[1]), int(t[0])), algo,
                          inflation_radius=radius)
                p2 = plan(fresh, (int(s[1]), int(s[0])), (int(t[1]), int(t[0])), algo,
                          inflation_radius=radius)
            except Exception as err:
                with pytest.raises(type(err)):
                    plan(fresh, (int(s[1]), int(s[0])), (int(t[1]), int(t[0])), algo,
                         inflation_radius=radius)
                continue
            assert p1.metrics.length == pytest.approx(p2.metrics.length)


def test_bad_operations_name_the_operation():
    for ops in ([{"op": "paint", "rect": {"x0": 0, "y0": 0, "x1": 1, "y1": 1}}],
                [{"op": "block"}],
                [{"op": "block", "rect": {"x0": 0, "y0": 0}}],
                [{"op": "cost", "rect": {"x0": 0, "y0": 0, "x1": 1, "y1": 1}, "value": 0.5}],
                [{"op": "block", "circle": {"x": 0, "y": 0, "r": -1}}],
                [{"op": "block", "polygon": [[0, 0], [1, 1]]}],
                [{"op": "clear", "value": 2, "rect": {"x0": 0, "y0": 0, "x1": 1, "y1": 1}}]):
        with pytest.raises(InvalidRequest) as e:
            parse_operations(ops)
        assert e.value.details["operation"] == 0
    with pytest.raises(InvalidRequest):
        parse_operations([])


def test_patch_and_plan_threads_share_one_grid():
    """Edits (which copy a grid's search arrays) while other threads plan on it with new
    movement models (which add derived arrays to the same search arrays): no error, and
    every plan on an edited grid is as long as the oracle says."""
    import threading
    from planner_core.edits import apply_operations, parse_operations
    from tests.helpers.oracle import distances
    rng = np.random.default_rng(5)
    blocked = rng.random((60, 60)) < 0.2
    blocked[0, 0] = blocked[59, 59] = False
    grid = Grid(blocked)
    plan(grid, (0, 0), (59, 59), "astar")
    errors, edited = [], []
    stop = threading.Event()
    models = [{"connectivity": 4}, {"corner_cutting": True}, {}, {"goal_tolerance": 1.0}]

    def planner():
        k = 0
        while not stop.is_set():
            try:
                plan(grid, (0, 0), (59, 59), "dijkstra", **models[k % len(models)])
            except PlanningError as e:
                if e.code != "NO_VALID_PATH":
                    errors.append(e)
            except Exception as e:              # the race this test is for
                errors.append(e)
            k += 1

    def editor():
        for k in range(200):
            x = int(rng.integers(5, 55))
            ops = parse_operations([{"op": "block", "rect": {"x0": x, "y0": 30, "x1": x,
                                                             "y1": 30}}])
            try:
                edited.append(apply_operations(grid, ops))
            except Exception as e:
                errors.append(e)
        stop.set()

    threads = [threading.Thread(target=planner) for _ in range(2)] + [
        threading.Thread(target=editor)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    assert not errors, errors[:3]
    for g in edited[::40]:
        try:
            got = plan(g, (0, 0), (59, 59), "astar").metrics.length
        except PlanningError as e:
            assert e.code == "NO_VALID_PATH"
            continue
        assert got == pytest.approx(distances(g.blocked, (0, 0))[59, 59])


def test_an_edit_keeps_its_deadline_and_its_bound():
    import time

    import pytest

    from planner_core.edits import MAX_EDIT_WORK, apply_operations, parse_operations
    from planner_core.errors import InvalidRequest, Timeout
    g = Grid(np.zeros((512, 512), bool))
    poly = [[256 + 250 * np.cos(a), 256 + 250 * np.sin(a)] for a in np.linspace(0, 6.28, 400)]
    ops = parse_operations([{"op": "block", "polygon": poly}])
    with pytest.raises(Timeout):
        apply_operations(g, ops, deadline=time.perf_counter() - 1)
    assert apply_operations(g, ops).blocked.sum() > 150_000
    many = parse_operations([{"op": "block", "polygon": poly}] * (MAX_EDIT_WORK // (512 * 512 * 400) + 1))
    with pytest.raises(InvalidRequest) as e:
        apply_operations(g, many)
    assert e.value.details["work"] > MAX_EDIT_WORK


def _covered(shape, pts, w, h):
    """The cells ``(x, y)`` a region covers, centre by centre, with no numpy: a rectangle's
    corners included, a circle's rim included, a polygon by the even-odd rule (its edge
    counted in)."""
    out = set()
    for y in range(h):
        for x in range(w):
            if shape == "rect":
                x0, y0, x1, y1 = pts
                inside = min(x0, x1) <= x <= max(x0, x1) and min(y0, y1) <= y <= max(y0, y1)
            elif shape == "circle":
                cx, cy, r = pts
                inside = (x - cx) ** 2 + (y - cy) ** 2 <= r * r + 1e-9
            else:
                inside, edge = False, False
                for (ax, ay), (bx, by) in zip(pts, pts[1:] + pts[:1]):
                    if (ay > y) != (by > y) and x < ax + (y - ay) * (bx - ax) / (by - ay):
                        inside = not inside
                    cross = (bx - ax) * (y - ay) - (by - ay) * (x - ax)
                    if (min(ax, bx) - 1e-9 <= x <= max(ax, bx) + 1e-9
                            and min(ay, by) - 1e-9 <= y <= max(ay, by) + 1e-9
                            and abs(cross) <= 1e-9 * max(1.0, math.hypot(bx - ax, by - ay))):
                        edge = True
                inside = inside or edge
            if inside:
                out.add((x, y))
    return out


coordinate = st.integers(-5, 30)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(shape=st.sampled_from(["rect", "circle", "polygon"]),
       pts=st.lists(st.tuples(coordinate, coordinate), min_size=3, max_size=7),
       r=st.integers(0, 12), band=st.sampled_from([1, 7, 1 << 20]))
def test_edit_regions_hold_the_cells_whose_centres_they_hold(shape, pts, r, band):
    """Property: rectangles, circles and polygons (any size, partly off the map) cover
    exactly the cells a plain centre-by-centre test says, whatever the band the polygon
    test runs in."""
    w, h = 25, 20
    if shape == "rect":
        (x0, y0), (x1, y1) = pts[0], pts[1]
        spec, ref = {"rect": {"x0": x0, "y0": y0, "x1": x1, "y1": y1}}, (x0, y0, x1, y1)
    elif shape == "circle":
        spec, ref = {"circle": {"x": pts[0][0], "y": pts[0][1], "r": r}}, (*pts[0], r)
    else:
        spec, ref = {"polygon": [list(p) for p in pts]}, [tuple(map(float, p)) for p in pts]
    g = Grid(np.zeros((h, w), bool))
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(edits, "BAND_CELLS", band)
        e = apply_operations(g, parse_operations([{"op": "block", **spec}]))
    got = {(int(x), int(y)) for y, x in np.argwhere(e.blocked)}
    assert got == _covered(shape, ref, w, h)
