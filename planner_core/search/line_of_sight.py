"""Exact line of sight between cell centres, as strict as the movement model.

The segment between the centres of two cells is walked cell by cell with integer
arithmetic (a supercover walk). Every cell whose interior it crosses must be free. Where it
passes exactly through a grid corner it moves diagonally, and then — as a diagonal step
does — it needs both side cells free unless corner cutting is on. So a segment never
crosses a blocked cell and, without corner cutting, never squeezes between two diagonally
touching blocked cells.
"""
import numpy as np
from numba import njit
from numba.cpython.unsafe.numbers import trailing_zeros

ONE = np.uint64(1)
ALL = np.uint64(0xFFFFFFFFFFFFFFFF)


@njit(cache=True, nogil=True)
def _point_box_d2(px, py, x0, y0, x1, y1):
    dx = max(x0 - px, 0.0, px - x1)
    dy = max(y0 - py, 0.0, py - y1)
    return dx * dx + dy * dy


@njit(cache=True, nogil=True)
def _point_segment_d2(px, py, ax, ay, bx, by):
    vx, vy = bx - ax, by - ay
    n2 = vx * vx + vy * vy
    t = ((px - ax) * vx + (py - ay) * vy) / n2 if n2 > 0.0 else 0.0
    t = min(1.0, max(0.0, t))
    ex, ey = ax + t * vx - px, ay + t * vy - py
    return ex * ex + ey * ey


@njit(cache=True, nogil=True)
def _segment_box_d2(ax, ay, bx, by, x0, y0, x1, y1):
    """Squared distance between the segment a-b and the box [x0, x1] x [y0, y1]."""
    # intersection (Liang-Barsky): distance 0
    lo, hi = 0.0, 1.0
    hit = True
    for p0, d, a, b in ((ax, bx - ax, x0, x1), (ay, by - ay, y0, y1)):
        if d == 0.0:
            if p0 < a or p0 > b:
                hit = False
        else:
            t1, t2 = (a - p0) / d, (b - p0) / d
            if t1 > t2:
                t1, t2 = t2, t1
            lo, hi = max(lo, t1), min(hi, t2)
    if hit and lo <= hi:
        return 0.0
    best = min(_point_box_d2(ax, ay, x0, y0, x1, y1), _point_box_d2(bx, by, x0, y0, x1, y1))
    if ax != bx or ay != by:
        for cx, cy in ((x0, y0), (x1, y0), (x0, y1), (x1, y1)):
            best = min(best, _point_segment_d2(cx, cy, ax, ay, bx, by))
    return best


@njit(cache=True, nogil=True)
def _clear_between(edges, stride, px, py, qx, qy, radius):
    """True when no point of the segment (px, py)-(qx, qy) (cell units, the padded grid's
    frame) comes closer than ``radius`` to an obstacle cell of ``edges`` (``uint64 [row,
    word]`` bits: the obstacles beside a free cell; the nearest obstacle point of any free
    point lies on one of those). Rows near the segment are read 64 cells a word, and only
    their obstacles are measured."""
    k = int(np.ceil(radius + 1.0))
    r2 = radius * radius - 1e-9
    near2 = (radius + 0.7072) ** 2
    n = edges.shape[0]
    lo_x, hi_x = max(0, int(min(px, qx)) - k), min(stride - 1, int(max(px, qx)) + k)
    lo_y, hi_y = max(0, int(min(py, qy)) - k), min(n - 1, int(max(py, qy)) + k)
    # per row, only the cells within k of where the segment runs in that row's band
    for cy in range(lo_y, hi_y + 1):
        if py == qy:
            xa, xb = min(px, qx), max(px, qx)
        else:
            t0 = (cy - k - py) / (qy - py)
            t1 = (cy + 1 + k - py) / (qy - py)
            t0, t1 = max(0.0, min(t0, t1)), min(1.0, max(t0, t1))
            if t0 > t1:
                continue
            xa = min(px + t0 * (qx - px), px + t1 * (qx - px))
            xb = max(px + t0 * (qx - px), px + t1 * (qx - px))
        x0, x1 = max(lo_x, int(xa) - k), min(hi_x, int(xb) + k)
        if x0 > x1:
            continue
        w0, w1 = x0 >> 6, x1 >> 6
        for w in range(w0, w1 + 1):
            bits = edges[cy, w]
            if w == w0:
                bits &= ALL << np.uint64(x0 & 63)
            if w == w1:
                bits &= ALL >> np.uint64(63 - (x1 & 63))
            while bits != 0:
                cx = (w << 6) + int(trailing_zeros(bits))
                bits &= bits - ONE
                # the box is at least (distance of its centre) - √2/2 away: test it
                # exactly only when its centre is within radius + √2/2
                if _point_segment_d2(cx + 0.5, cy + 0.5, px, py, qx, qy) < near2 and \
                        _segment_box_d2(px, py, qx, qy, float(cx), float(cy), cx + 1.0,
                                        cy + 1.0) < r2:
                    return False
    return True


@njit(cache=True, nogil=True)
def segment_clear_of(edges, stride, a, b, radius):
    """True when no point of the segment between the centres of flat cells ``a`` and
    ``b`` comes closer than ``radius`` (cells) to an obstacle (``edges`` as in
    :func:`_clear_between`): the exact test along the whole segment, which the margin
    filter of :func:`visible_kernel` must agree with."""
    return _clear_between(edges, stride, a % stride + 0.5, a // stride + 0.5,
                          b % stride + 0.5, b // stride + 0.5, radius)


@njit(cache=True, nogil=True, inline="always")
def _walk(blocked, field, edges, stride, a, b, corner_cutting, radius, margin):
    """Walk the segment between flat cells ``a`` and ``b`` cell by cell: False when it
    enters a blocked cell, or passes a grid corner between two blocked side cells without
    corner cutting. With ``margin`` (a constant at each call, so each caller compiles its
    own loop) and a ``radius``, each run of margin cells it crosses (bit 1 of
    ``field``) is measured exactly against ``edges`` when it ends, from where it was
    entered to where it was left; runs closer than the band that test reads around them
    (2·⌈radius + 1⌉ cells) are measured as one. False when one comes too close."""
    x, y = a % stride, a // stride
    bx, by = b % stride, b // stride
    px, py, qx, qy = x + 0.5, y + 0.5, bx + 0.5, by + 0.5
    nx, ny = abs(bx - x), abs(by - y)
    sx = 1 if bx > x else -1
    sy = 1 if by > y else -1
    join = 2 * int(np.ceil(radius + 1.0))
    ix = 0
    iy = 0
    run = 0.0 if margin and field[a] & 2 else -1.0   # where the open margin run began
    end = 0.0                                         # where it last left the margin
    gap = 0                                           # cells since, none in the margin
    while ix < nx or iy < ny:
        # compare the parameters of the next vertical and horizontal grid-line crossings
        t = (1 + 2 * ix) * ny - (1 + 2 * iy) * nx
        across = t <= 0
        if t == 0:
            if not corner_cutting and (blocked[y * stride + x + sx]
                                       or blocked[(y + sy) * stride + x]):
                return False
            x += sx
            y += sy
            ix += 1
            iy += 1
        elif across:
            x += sx
            ix += 1
        else:
            y += sy
            iy += 1
        c = y * stride + x
        if blocked[c]:
            return False
        if not margin:
            continue
        # the parameter where the walk entered this cell is computed only where a run
        # begins or ends (a division per cell made the walk several times slower)
        if field[c] & 2:
            if run < 0.0:
                run = (2 * ix - 1) / (2.0 * nx) if across else (2 * iy - 1) / (2.0 * ny)
            gap = 0
        elif run >= 0.0:
            if gap == 0:
                end = (2 * ix - 1) / (2.0 * nx) if across else (2 * iy - 1) / (2.0 * ny)
            gap += 1
            if gap > join:
                if not _clear_between(edges, stride, px + run * (qx - px),
                                      py + run * (qy - py), px + end * (qx - px),
                                      py + end * (qy - py), radius):
                    return False
                run = -1.0
    if run < 0.0:
        return True
    stop = 1.0 if gap == 0 else end
    return _clear_between(edges, stride, px + run * (qx - px), py + run * (qy - py),
                          px + stop * (qx - px), py + stop * (qy - py), radius)


@njit(cache=True, nogil=True)
def line_of_sight(blocked, stride, a, b, corner_cutting):
    """True when the segment between flat cells ``a`` and ``b`` is clear."""
    return _walk(blocked, blocked, np.zeros((0, 1), np.uint64), stride, a, b,
                 corner_cutting, 0.0, False)


@njit(cache=True, nogil=True)
def visible_kernel(blocked, field, edges, radius, stride, a, b, corner_cutting):
    """The one segment test of smoothing and any-angle search: line of sight on the
    (inflated) grid and, with a clearance radius, no point of the segment closer than
    ``radius`` to an obstacle. ``field`` is the clearance field
    (:meth:`planner_core.search_grid.SearchGrid.clearance_field`): bit 0 an obstacle, bit 1 a cell
    whose centre is closer than radius + √2/2 to one; ``edges`` its obstacles beside a
    free cell as row bitsets. A segment that passes no such cell is clear (each of its
    points is within √2/2 of a cell centre at least that far from every obstacle); only
    the runs that do get the exact test, as the walk meets them."""
    if radius <= 0.0:
        return _walk(blocked, field, edges, stride, a, b, corner_cutting, 0.0, False)
    return _walk(blocked, field, edges, stride, a, b, corner_cutting, radius, True)
