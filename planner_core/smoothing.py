"""Path post-processing: the paper's redundant point deletion (section 3.3).

Walk the grid path keeping an anchor; the point after the anchor is dropped when it is
collinear with its neighbours or when the segment from the anchor to the point after it has
line of sight (:mod:`planner_core.search.line_of_sight`, as strict as the movement model).
Passes repeat until one drops nothing.
"""
import numpy as np
from numba import njit

from . import budget
from .search.line_of_sight import visible_kernel
from .search.moves import TIMED_OUT, now

SMOOTHING = ("none", "redundant_point_deletion")


@njit(cache=True, nogil=True)
def _collinear(a, b, c, stride):
    ax, ay = a % stride, a // stride
    bx, by = b % stride, b // stride
    cx, cy = c % stride, c // stride
    return (bx - ax) * (cy - ay) == (by - ay) * (cx - ax)


@njit(cache=True, nogil=True)
def _delete_redundant(blocked, field, edges, radius, stride, path, corner_cutting, deadline):
    pts = path.copy()
    n = pts.shape[0]
    changed = True
    while changed and n > 2:
        changed = False
        out = np.empty(n, np.int64)
        out[0] = pts[0]
        m = 1
        anchor = pts[0]
        for i in range(1, n - 1):
            if deadline > 0.0 and (i & 63) == 0 and now() > deadline:
                return pts, False
            nxt = pts[i + 1]
            if _collinear(anchor, pts[i], nxt, stride) or visible_kernel(
                    blocked, field, edges, radius, stride, anchor, nxt, corner_cutting):
                changed = True
            else:
                out[m] = pts[i]
                m += 1
                anchor = pts[i]
        out[m] = pts[n - 1]
        pts = out[:m + 1].copy()
        n = m + 1
    return pts, True


def redundant_point_deletion(sg, path, corner_cutting: bool,
                             deadline: float = 0.0) -> np.ndarray:
    """Waypoints (flat indices of ``sg``) left of ``path`` after redundant point deletion;
    TIMEOUT when ``deadline`` (a perf_counter value, 0 = none) passes first."""
    if len(path) <= 2:
        return np.asarray(path, np.int64)
    pts, done = _delete_redundant(sg.blocked, sg.clearance_field(), sg.clearance_edges(),
                                  sg.radius, sg.stride,
                                  np.asarray(path, np.int64), bool(corner_cutting), deadline)
    if not done:
        raise budget.spent(TIMED_OUT, {"stage": "redundant point deletion"})
    return pts


def visible(sg, a: tuple[int, int], b: tuple[int, int], corner_cutting: bool) -> bool:
    """Line of sight between the centres of cells ``a`` and ``b`` (``(x, y)``) on ``sg``,
    honouring its robot clearance."""
    return bool(visible_kernel(sg.blocked, sg.clearance_field(), sg.clearance_edges(),
                               sg.radius, sg.stride,
                               sg.index(*a), sg.index(*b), bool(corner_cutting)))
