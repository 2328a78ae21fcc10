"""A fleet's errands (:class:`Errand`: work for one robot, with its states) and how free
robots take them: all at once, at least total true distance (steps on the fleet's graph,
from the errands' shared distance tables, :mod:`.goal_tables`), by the Hungarian method
(scipy's ``linear_sum_assignment``). Errands that waited ``max_wait`` steps or more go
before the others whatever their distance, the oldest first, so a far errand is never left
waiting for good."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Literal

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..budget import Deadline
from ..errors import InvalidRequest
from ..frames import to_cell
from ..grid import Grid
from .goal_tables import GoalTables

#: the cost of a robot and an errand that cannot reach each other
FAR = 1e9
#: what an overdue errand's cost is lowered by per step it waited (more than any distance)
URGENT = 1e5
#: steps an errand waits before it goes before nearer ones
MAX_WAIT = 100
#: robots and pool errands one step's assignment matches at most (the rest wait a step)
MAX_MATCH, MAX_CHOICE = 256, 512
#: the share of what is left of a step's budget its matching may spend (building the
#: errands' distance tables); errands without one by then wait for the next step
ASSIGN_SHARE = 0.3

ErrandStatus = Literal["waiting", "assigned", "done", "failed"]


@dataclass
class Errand:
    """Work for one robot: ``cells`` to visit in order (pick, then drop); ``next`` the
    index of the next one. ``robot``: the robot that must do it, then the one doing it.
    ``added``, ``assigned_step`` and ``step`` (when it ended) are step numbers."""
    cells: list[list[int]]
    priority: float = 0.0
    robot: str | None = None
    added: int = 0
    next: int = 0
    status: ErrandStatus = "waiting"
    assigned_step: int | None = None
    step: int | None = None
    reason: str | None = None

    @property
    def goal(self) -> list[int]:
        return self.cells[self.next]

    def row(self, eid: str) -> dict:
        """The errand as a fleet session lists it."""
        out = {"id": eid, "status": self.status, "next": self.next,
               "cells": [{"x": x, "y": y} for x, y in self.cells],
               "priority": self.priority, "robot": self.robot}
        if self.step is not None:
            out["step"] = self.step
        if self.reason is not None:
            out["reason"] = self.reason
        return out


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
                   deadline: float = 0.0, busy: np.ndarray | None = None,
                   extra: np.ndarray | None = None) -> list[tuple[int, int]]:
    """``(robot index, errand index)`` pairs for robots at vertices ``robots`` and errands
    at vertices ``errands``: each robot at most one errand, as many pairs as the smaller
    side, least total distance, with the errands that ``waited`` (steps, per errand)
    ``max_wait`` or more first, the oldest first; pairs that cannot reach each other are
    left out. One robot at a time is bound for a cell (:func:`open_errands`: robots that
    may not follow one another jam around a cell several go to). ``extra``: per errand, a
    cost added to every robot's distance to it (the rest of a task of several errands)."""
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
    d = tables.distances(slots[slots >= 0], np.asarray(robots, np.int64)).T.astype(np.float64)
    far = d == tables.unreachable
    if extra is not None:
        d += np.asarray(extra, np.float64)[known][None, :]
    if waited is not None:
        w = np.asarray(waited, np.float64)[known]
        d -= URGENT * np.where(w >= max_wait, w, 0.0)[None, :]
    d[far] = FAR
    rows, cols = linear_sum_assignment(d)
    return [(int(r), int(known[c])) for r, c in zip(rows, cols) if not far[r, c]]


def errand_of(e, grid: Grid, session, unreachable: Callable[[list], str | None],
              full: int | None = None) -> Errand:
    """The new errand of a request's ``e`` (``id``, ``cells`` as ``{"x", "y"}``,
    ``priority``, ``robot``) in ``session`` (its ``errands``, ``ids``, ``next_step``), or
    INVALID_REQUEST saying why not: the session holds ``full`` open errands already, a cell
    off the map, its id taken, a robot not of the session, or ``unreachable(cells)``."""
    if full is not None:
        raise InvalidRequest(f"the session holds {full} open errands, as many as it may: "
                             "add more as these end", {"errand": e.id, "reason": "full",
                                                       "max_errands": full})
    cells = [to_cell(grid, p["x"], p["y"], "cell", f"errands[{e.id}]")[0] for p in e.cells]
    if e.id in session.errands:
        raise InvalidRequest(f"errand {e.id!r} exists in this session",
                             {"errand": e.id, "reason": "duplicate"})
    if e.robot is not None and e.robot not in session.ids:
        raise InvalidRequest(f"errand {e.id!r} names robot {e.robot!r}, not in this "
                             "session", {"errand": e.id, "robot": e.robot})
    why = unreachable(cells)
    if why is not None:
        raise InvalidRequest(f"errand {e.id!r} cannot be reached: {why}",
                             {"errand": e.id, "reason": "unreachable"})
    return Errand([list(c) for c in cells], e.priority, e.robot, session.next_step)


def take_errands(doing: list[str | None], errands: dict[str, Errand], ids: list[str],
                 planner, vertex: np.ndarray, t: int,
                 deadline: Deadline) -> list[tuple[int, str]]:
    """Which free robots (``doing[i]`` None) take which waiting errands at step ``t``, as
    ``(robot index, errand id)``: errands naming a robot go to it first; then, of the
    pool's errands that may be matched now (:func:`open_errands`), the first
    :data:`MAX_CHOICE` by priority and age, at least total true distance
    (:func:`assign_nearest`, ``planner``'s tables, robots at ``vertex``), at most
    :data:`MAX_MATCH` robots a step."""
    free = {i for i, e in enumerate(doing) if e is None}
    out: list[tuple[int, str]] = []
    index = {rid: i for i, rid in enumerate(ids)}
    pool = []
    for eid, e in errands.items():
        if e.status != "waiting":
            continue
        i = index.get(e.robot) if e.robot is not None else None
        if i is not None:
            if i in free:
                free.discard(i)
                out.append((i, eid))
            continue
        pool.append((-e.priority, e.added, eid))
    if not free or not pool:
        return out
    robots = sorted(free)[:MAX_MATCH]
    order = [eid for _, _, eid in sorted(pool)]
    starts = planner.vertices(np.array([errands[eid].cells[0] for eid in order], np.int64))
    busy = [errands[e].goal for e in doing if e is not None] + \
        [errands[eid].goal for _, eid in out]
    ok = open_errands(starts, planner.vertices(np.array(busy, np.int64).reshape(-1, 2)))
    pick = np.flatnonzero(ok)[:MAX_CHOICE]     # errands behind busy cells do not crowd out
    chosen = [order[k] for k in pick]
    waited = np.array([t - errands[eid].added for eid in chosen], np.float64)
    pairs = assign_nearest(planner.tables, vertex[robots], starts[pick], waited=waited,
                           deadline=deadline.kernel)
    return out + [(robots[r], chosen[k]) for r, k in pairs]
