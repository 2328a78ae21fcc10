"""Errand assignment of our own: the robots that need an errand take errands from a pool,
all at once, at least total true distance (steps on the fleet's graph, from the errands'
shared distance tables, :mod:`.goal_tables`), by the Hungarian method (scipy's
``linear_sum_assignment``). Errands that waited ``max_wait`` steps or more go before the
others whatever their distance, the oldest first, so a far errand is never left waiting
for good."""
from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from .goal_tables import GoalTables

#: the cost of a robot and an errand that cannot reach each other
FAR = 1e9
#: what an overdue errand's cost is lowered by per step it waited (more than any distance)
URGENT = 1e5
#: steps an errand waits before it goes before nearer ones
MAX_WAIT = 100


def open_errands(errands: np.ndarray, busy: np.ndarray | None = None) -> np.ndarray:
    """The errands (at vertices ``errands``, in the order they are to be served) that may
    be matched now, one robot at a time bound for a cell: not at a vertex of ``busy`` (the
    goals of robots on errands), and of errands at one vertex only the first."""
    errands = np.asarray(errands, np.int64)
    _, first = np.unique(errands, return_index=True)
    out = np.zeros(len(errands), bool)
    out[first] = True
    if busy is not None and len(busy):
        out &= ~np.isin(errands, np.asarray(busy, np.int64))
    return out


def assign_nearest(tables: GoalTables, robots: np.ndarray, errands: np.ndarray,
                   waited: np.ndarray | None = None, max_wait: int = MAX_WAIT,
                   deadline: float = 0.0, busy: np.ndarray | None = None
                   ) -> list[tuple[int, int]]:
    """``(robot index, errand index)`` pairs for robots at vertices ``robots`` and errands
    at vertices ``errands``: each robot at most one errand, as many pairs as the smaller
    side, least total distance, with the errands that ``waited`` (steps, per errand)
    ``max_wait`` or more first, the oldest first; pairs that cannot reach each other are
    left out. One robot at a time is bound for a cell (:func:`open_errands`: robots that
    may not follow one another jam around a cell several go to)."""
    if len(robots) == 0 or len(errands) == 0:
        return []
    errands = np.asarray(errands, np.int64)
    cand = np.flatnonzero(open_errands(errands, busy))
    if len(cand) == 0:
        return []
    slots = tables.slots(errands[cand], deadline)
    known = cand[slots >= 0]
    if len(known) == 0:
        return []
    d = tables.slab[slots[slots >= 0]][:, np.asarray(robots, np.int64)].T.astype(np.float64)
    far = d == tables.unreachable
    if waited is not None:
        w = np.asarray(waited, np.float64)[known]
        d -= URGENT * np.where(w >= max_wait, w, 0.0)[None, :]
    d[far] = FAR
    rows, cols = linear_sum_assignment(d)
    return [(int(r), int(known[c])) for r, c in zip(rows, cols) if not far[r, c]]
