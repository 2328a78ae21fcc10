"""The one number parser and the edit geometry, by property (hypothesis): whatever a client
sends, a number is refused with the field's name or comes back finite and in range, and an
edit covers exactly the cells its region holds (an independent reference: a winding number
for polygons, the distance for circles, the corners for rectangles)."""
import math

import numpy as np
from hypothesis import given, settings, strategies as st

from planner_core import Grid, numbers
from planner_core.edits import apply_operations, parse_operations
from planner_core.errors import PlanningError

ANY = st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=True),
                st.text(max_size=20), st.lists(st.integers(), max_size=3),
                st.integers(min_value=10 ** 15, max_value=10 ** 400))


@given(ANY, st.floats(-1e16, 1e16), st.floats(-1e16, 1e16), st.booleans())
def test_a_number_is_in_range_or_refused_by_name(v, lo, hi, integer):
    lo, hi = min(lo, hi), max(lo, hi)
    try:
        out = numbers.number(v, "speed", minimum=lo, maximum=hi, integer=integer)
    except PlanningError as e:
        assert e.code == "INVALID_REQUEST" and e.details["field"] == "speed"
        assert isinstance(e.details["value"], (type(None), bool, int, float, str))
        return
    assert math.isfinite(out) and max(lo, -numbers.MAX_MAGNITUDE) <= out <= \
        min(hi, numbers.MAX_MAGNITUDE)
    assert not integer or float(out).is_integer()


@given(st.text(max_size=50))
def test_a_number_as_text_is_ascii_and_finite_or_refused(text):
    try:
        out = numbers.number_text(text, "origin[0]")
    except PlanningError as e:
        assert e.details["field"] == "origin[0]"
        return
    assert math.isfinite(out) and text.strip().isascii()


def test_the_reported_cases():
    for v in (10 ** 400, -(10 ** 401), float("nan"), float("inf"), 1e308 * 10, True, "3"):
        try:
            numbers.number(v, "timeout_ms", minimum=0)
        except PlanningError as e:
            assert e.code == "INVALID_REQUEST"
        else:
            raise AssertionError(v)
    for text in ("²", "١٢", "-,-", "1e400", "nan", "inf", "0x10", " 12 "):
        try:
            out = numbers.number_text(text, "goal[0]")
        except PlanningError:
            continue
        assert text.strip() == "12" and out == 12.0


GRID = Grid(np.zeros((12, 14), bool))
coord = st.floats(-5, 20).map(lambda v: round(v, 3) + 0.0137)   # no centre on an edge


def winding(px, py, poly) -> bool:
    """Inside by the winding number (nonzero) — for simple polygons, what even-odd gives."""
    w = 0
    for (ax, ay), (bx, by) in zip(poly, poly[1:] + poly[:1]):
        cross = (bx - ax) * (py - ay) - (px - ax) * (by - ay)
        if ay <= py < by and cross > 0:
            w += 1
        elif by <= py < ay and cross < 0:
            w -= 1
    return w != 0


def covered(ops) -> set:
    g = apply_operations(GRID, parse_operations(ops))
    ys, xs = np.nonzero(g.blocked)
    return set(zip(xs.tolist(), ys.tolist()))


@settings(max_examples=60, deadline=None)
@given(st.tuples(coord, coord), st.floats(1, 9), st.integers(3, 7), st.floats(0, 6.28))
def test_a_star_shaped_polygon_covers_the_cells_inside_it(centre, radius, n, turn):
    cx, cy = centre
    angles = sorted((turn + 2 * math.pi * k / n) % (2 * math.pi) for k in range(n))
    poly = [(cx + radius * math.cos(a) * (0.6 + 0.4 * (k % 2)),
             cy + radius * math.sin(a) * (0.6 + 0.4 * (k % 2))) for k, a in enumerate(angles)]
    want = {(x, y) for x in range(14) for y in range(12) if winding(x, y, poly)}
    assert covered([{"op": "block", "polygon": [list(p) for p in poly]}]) == want


@settings(max_examples=60, deadline=None)
@given(coord, coord, st.floats(0, 8), coord, coord, coord, coord)
def test_circles_and_rectangles_cover_what_they_hold(cx, cy, r, x0, y0, x1, y1):
    want = {(x, y) for x in range(14) for y in range(12) if (x - cx) ** 2 + (y - cy) ** 2 <= r * r}
    assert covered([{"op": "block", "circle": {"x": cx, "y": cy, "r": r}}]) == want
    want = {(x, y) for x in range(14) for y in range(12)
            if min(x0, x1) <= x <= max(x0, x1) and min(y0, y1) <= y <= max(y0, y1)}
    assert covered([{"op": "block", "rect": {"x0": x0, "y0": y0, "x1": x1, "y1": y1}}]) == want


@settings(max_examples=80, deadline=None)
@given(st.lists(st.one_of(st.integers(-10 ** 400, 10 ** 400), st.floats(), st.booleans()),
                min_size=4, max_size=4))
def test_any_numbers_in_an_edit_are_applied_or_refused(vals):
    x, y, r, v = vals
    for op in ({"op": "block", "circle": {"x": x, "y": y, "r": r}},
               {"op": "cost", "value": v, "rect": {"x0": x, "y0": y, "x1": r, "y1": v}},
               {"op": "clear", "polygon": [[x, y], [r, v], [v, x]]}):
        try:
            apply_operations(GRID, parse_operations([op]))
        except PlanningError as e:
            assert e.code == "INVALID_REQUEST" and "operations[0]" in e.message


def test_all_whole_accepts_only_what_number_takes_as_whole():
    """The many-cells fast path says yes only where number(..., integer=True) would."""
    for values in ([0.0, 3.0, -7.0], [1e15], [2.5], [float("nan")], [float("inf")], [1e16]):
        want = True
        for v in values:
            try:
                numbers.number(v, "x", integer=True)
            except PlanningError:
                want = False
        assert numbers.all_whole(np.array(values)) is want, values
