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


@njit(cache=True, nogil=True)
def line_of_sight(blocked, stride, a, b, corner_cutting):
    """True when the segment between flat cells ``a`` and ``b`` is clear."""
    x, y = a % stride, a // stride
    bx, by = b % stride, b // stride
    nx, ny = abs(bx - x), abs(by - y)
    sx = 1 if bx > x else -1
    sy = 1 if by > y else -1
    ix = 0
    iy = 0
    while ix < nx or iy < ny:
        # compare the parameters of the next vertical and horizontal grid-line crossings
        t = (1 + 2 * ix) * ny - (1 + 2 * iy) * nx
        if t == 0:
            if not corner_cutting and (blocked[y * stride + x + sx]
                                       or blocked[(y + sy) * stride + x]):
                return False
            x += sx
            y += sy
            ix += 1
            iy += 1
        elif t < 0:
            x += sx
            ix += 1
        else:
            y += sy
            iy += 1
        if blocked[y * stride + x]:
            return False
    return True


@njit(cache=True)
def _point_box_d2(px, py, x0, y0, x1, y1):
    dx = max(x0 - px, 0.0, px - x1)
    dy = max(y0 - py, 0.0, py - y1)
    return dx * dx + dy * dy


@njit(cache=True)
def _point_segment_d2(px, py, ax, ay, bx, by):
    vx, vy = bx - ax, by - ay
    t = ((px - ax) * vx + (py - ay) * vy) / (vx * vx + vy * vy)
    t = min(1.0, max(0.0, t))
    ex, ey = ax + t * vx - px, ay + t * vy - py
    return ex * ex + ey * ey


@njit(cache=True)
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
def segment_clear_of(obstacles, stride, a, b, radius):
    """True when no point of the segment between the centres of flat cells ``a`` and
    ``b`` comes closer than ``radius`` (cells) to a blocked cell of ``obstacles``."""
    k = int(np.ceil(radius + 1.0))
    x, y = a % stride, a // stride
    ex, ey = b % stride, b // stride
    px, py, qx, qy = x + 0.5, y + 0.5, ex + 0.5, ey + 0.5
    r2 = radius * radius - 1e-9
    n = obstacles.shape[0] // stride
    lo_x, hi_x = max(0, min(x, ex) - k), min(stride - 1, max(x, ex) + k)
    lo_y, hi_y = max(0, min(y, ey) - k), min(n - 1, max(y, ey) + k)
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
        for cx in range(max(lo_x, int(xa) - k), min(hi_x, int(xb) + k) + 1):
            if obstacles[cy * stride + cx] and _segment_box_d2(
                    px, py, qx, qy, float(cx), float(cy), cx + 1.0, cy + 1.0) < r2:
                return False
    return True


@njit(cache=True, nogil=True)
def visible_kernel(blocked, obstacles, radius, stride, a, b, corner_cutting):
    """The one segment test of smoothing and any-angle search: line of sight on the
    (inflated) grid and, with a clearance radius, no point of the segment closer than
    ``radius`` to an obstacle."""
    if not line_of_sight(blocked, stride, a, b, corner_cutting):
        return False
    return radius <= 0.0 or segment_clear_of(obstacles, stride, a, b, radius)
